"""A ready calibration's draft is typeset ahead (#31, 13): the reviewer's first preview is a cache hit, and
the page says while the draft is being typeset. Run with committed data (a background thread reads the
database through its own connection), the worker held by a job of the test's own so that what the page
says while the draft waits is seen, not raced."""

import hashlib
import threading

import pytest
from django.core.cache import cache
from django.urls import reverse
from django.utils import timezone

from reports import drafts
from reports import services as workflow
from reports.pdf import certificate_html
from tests.factories import decided, new_calibration


def cached_draft(calibration):
    html = certificate_html(calibration=calibration, number=None, revision=0, issued_at=timezone.now(),
                            signatory=None, signatory_role="", draft=True)
    return cache.get("draft:" + hashlib.sha256(html.encode()).hexdigest())


@pytest.fixture
def ready(transactional_db, lab_setup, people, settings):
    settings.DRAFTS_AHEAD = True
    calibration = new_calibration(lab_setup, user=people["tech"])
    return calibration


def test_a_ready_calibrations_draft_is_typeset_ahead_and_its_page_says_so(ready, people, client):
    client.force_login(people["reviewer"])
    # not ready (its model check waits for a decision): nothing is typeset ahead
    client.get(ready.get_absolute_url())
    drafts.wait()
    assert cached_draft(ready) is None and not drafts.preparing(ready)
    decided(ready, people)  # the decision settles its last blocker: typeset once it commits
    drafts.wait()
    assert cached_draft(ready) is not None and not drafts.preparing(ready)

    # a change makes a new draft: the page, seeing it ready, queues it; while it waits, the page says so
    cache.clear()
    gate = threading.Event()
    drafts._worker.submit(gate.wait, 30)  # the one worker busy: the draft's job waits behind this one
    try:
        page = client.get(ready.get_absolute_url()).content.decode()
        assert drafts.preparing(ready)
        assert 'id="draft-preparing" role="status">being typeset ahead' in page
        again = client.get(ready.get_absolute_url()).content.decode()  # queued once, not once per view
        assert 'id="draft-preparing"' in again and len(drafts._futures) == 1
    finally:
        gate.set()
    drafts.wait()
    assert not drafts.preparing(ready)
    made = cached_draft(ready)
    assert made is not None and made.startswith(b"%PDF")
    # the reviewer's first preview is the draft typeset ahead, byte for byte
    preview = client.get(reverse("reports:preview", args=[ready.pk]))
    assert preview.status_code == 200 and preview.content == made
    page = client.get(ready.get_absolute_url()).content.decode()
    assert 'id="draft-preparing"' not in page and 'id="draft-typeset">typeset: it opens at once' in page
    assert drafts._futures == []  # typeset: viewing the page queues nothing more


def test_a_submission_queues_the_draft_and_drafts_ahead_can_be_turned_off(ready, people, settings):
    decided(ready, people)
    drafts.wait()
    cache.clear()
    workflow.calibration_submit(calibration=ready, user=people["tech"])
    drafts.wait()
    assert cached_draft(ready) is not None
    cache.clear()
    settings.DRAFTS_AHEAD = False
    assert drafts.schedule(ready) is False
    drafts.wait()
    assert cached_draft(ready) is None and not drafts.preparing(ready)


def test_a_decision_that_leaves_a_blocker_typesets_nothing(ready, people, settings):
    """The decision queues the job; the job typesets only a calibration still ready when it runs."""
    settings.LAB_ADDRESS = ""  # one more blocker: the laboratory's address
    decided(ready, people)
    drafts.wait()
    assert cached_draft(ready) is None and not drafts.preparing(ready)
