"""Draft certificates typeset ahead (#31, 13).

A reviewer's first preview typeset the draft while they waited (1.0-1.5 s idle, 3-6 s on a loaded machine).
When a calibration becomes ready (its page shows it ready, it is submitted, a decision settles its model
check), its draft is typeset in the background and kept in the shared cache under the SHA-256 of its HTML
(``reports.pdf.render_draft``), so the preview that follows is a cache hit. The draft's HTML holds no one's
name and no time of day: the same calibration gives the same draft for whoever previews it that day.

One worker thread per process typesets one draft at a time; the shared cache says, to every process, which
calibrations are being typeset (the page says so). Setting ``DRAFTS_AHEAD = False`` turns it off.
"""

import logging
from concurrent.futures import Future, ThreadPoolExecutor

from django.conf import settings
from django.core.cache import cache
from django.db import close_old_connections, transaction
from django.utils import timezone

from calibration.models import Calibration
from reports.pdf import draft_html, draft_key, render_draft
from reports.readiness import readiness
from reports.selectors import revised_certificate

logger = logging.getLogger(__name__)

_worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="draft-ahead")
_futures: list[Future] = []
PREPARING_S = 300  # a job that died (its process stopped) stops being "in preparation" after this long


def _preparing_key(pk: int) -> str:
    return f"draft-preparing:{pk}"


def _draft(calibration: Calibration, user=None) -> dict:
    amends = revised_certificate(calibration)
    return {"calibration": calibration, "number": amends.number if amends else None,
            "revision": amends.revision + 1 if amends else 0, "issued_at": timezone.now(), "signatory": user,
            "amends": amends, "reason": calibration.amendment_reason}


def draft_pdf(calibration: Calibration, user=None) -> bytes:
    """The draft certificate of ``calibration`` as the preview shows it (from the cache when it is there)."""
    return render_draft(**_draft(calibration, user))


def typeset(calibration: Calibration) -> bool:
    """Whether the draft of ``calibration`` as it is now is in the shared cache (its HTML made, ~20 ms)."""
    return cache.get(draft_key(draft_html(**_draft(calibration)))) is not None


def ahead(calibration: Calibration) -> str:
    """For a ready calibration's page: "typeset" (its preview opens at once), else "preparing" (queued or
    being typeset now, by this process or another); "" when drafts ahead are turned off."""
    if not getattr(settings, "DRAFTS_AHEAD", True):
        return ""
    if preparing(calibration):
        return "preparing"
    if typeset(calibration):
        return "typeset"
    schedule(calibration)
    return "preparing"


def schedule(calibration: Calibration) -> bool:
    """Typeset ``calibration``'s draft in the background once the current transaction commits (True when a
    job will be queued; False when one is already running, or drafts ahead are turned off)."""
    if not getattr(settings, "DRAFTS_AHEAD", True) or preparing(calibration):
        return False
    pk = calibration.pk

    def queue():  # after the commit: a rolled-back change typesets nothing and leaves no "in preparation"
        if cache.add(_preparing_key(pk), True, PREPARING_S):
            _futures.append(_worker.submit(_prepare, pk))

    transaction.on_commit(queue)
    return True


def preparing(calibration: Calibration) -> bool:
    """Whether ``calibration``'s draft is being typeset now (by this process or another)."""
    return bool(cache.get(_preparing_key(calibration.pk)))


def wait() -> None:
    """Wait for the queued jobs of this process (a command or a test that needs the drafts made)."""
    while _futures:
        _futures.pop(0).result()


def _prepare(pk: int) -> None:
    close_old_connections()
    try:
        calibration = Calibration.objects.filter(pk=pk).first()  # still ready: a draft worth typesetting
        if calibration is not None and readiness(calibration).ready:
            draft_pdf(calibration)
    except Exception:  # a draft that cannot be typeset now is typeset by the preview, which says why
        logger.exception("The draft of calibration #%s could not be typeset ahead", pk)
    finally:
        cache.delete(_preparing_key(pk))
        close_old_connections()
