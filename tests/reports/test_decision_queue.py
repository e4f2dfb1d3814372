"""A failed model check waits in a reviewer's queue (issue #31, 2): the technician asks a reviewer to decide,
the calibration is on every reviewer's dashboard who may decide ("Awaiting your decision (model check)", and in
the navigation's count) and on the technician's ("Waiting for a reviewer's decision") until one decides; the
decision then collapses to one line that can be opened to change it."""

import re

from django.core.management import call_command
from django.urls import reverse

from calibration import services as lab
from calibration.models import Calibration
from reports.models import WorkflowEvent
from tests.factories import REVIEWER, TECHNICIAN, make_user


def dashboard(client, user) -> str:
    client.force_login(user)
    return client.get(reverse("home")).content.decode()


def waiting_badge(html: str) -> int:
    found = re.search(r'title="waiting for you">(\d+)<', html)
    return int(found.group(1)) if found else 0


def test_a_failed_model_check_waits_in_the_reviewers_queue_until_one_decides(client, calibration, people):
    tech, reviewer = people["tech"], people["reviewer"]
    editor = make_user("editor", TECHNICIAN, REVIEWER)  # changed the calibration: may not decide on it
    lab.record_update(obj=calibration, fields={"shutter": "Aerotop"}, user=editor)
    page_url = calibration.get_absolute_url()
    client.force_login(tech)
    page = client.get(page_url).content.decode()
    assert 'id="decision-ask"' in page and "Ask a reviewer to decide" in page
    assert "No failed model check waits for your decision." in dashboard(client, reviewer)
    client.force_login(tech)
    response = client.post(reverse("reports:model-check-request", args=[calibration.pk]),
                           {"note": "both plates reduced"})
    assert response.status_code == 302
    client.post(reverse("reports:model-check-request", args=[calibration.pk]), {"note": "again"})
    assert WorkflowEvent.objects.filter(calibration=calibration, kind="decision_requested").count() == 1
    mine = dashboard(client, tech)
    assert f"Calibration #{calibration.pk}" in mine.split('id="waiting-decision"')[1]
    page = client.get(page_url).content.decode()
    assert "Waiting for a reviewer's decision on the model check" in page and 'id="decision-ask"' not in page
    theirs = dashboard(client, reviewer)
    queue = theirs.split('id="to-decide"')[1].split("</section>")[0]
    assert "Awaiting your decision (model check)" in theirs and f"Calibration #{calibration.pk}" in queue
    assert "both plates reduced" in queue and waiting_badge(theirs) == 1
    assert f"Calibration #{calibration.pk}" not in dashboard(client, editor).split('id="to-decide"')[1].split(
        "</section>")[0]
    client.force_login(reviewer)
    page = client.get(page_url).content.decode()
    summary = page.split('id="residual-summary"')[1].split("</table>")[0]
    from reports.certification import certified_figures

    plate = certified_figures(calibration)["plates"][0]
    worst = max(plate["residuals"], key=lambda r: abs(r["mm"]))
    assert "<td>1A</td>" in summary and f"{plate['residual_rms_mm'] * 1000:.1f}" in summary
    assert f"{worst['bank']} at {worst['beta_deg']:g}°: {worst['mm'] * 1000:.1f}".replace("-", "−") in summary or \
        f"{worst['bank']} at {worst['beta_deg']:g}°: {worst['mm'] * 1000:.1f}" in summary
    client.post(reverse("reports:model-check", args=[calibration.pk]),
                {"cause": "the residual is the same on both plates", "decision": "issue_scaled"})
    theirs = dashboard(client, reviewer)
    assert "No failed model check waits for your decision." in theirs and waiting_badge(theirs) == 0
    assert 'id="waiting-decision"' not in dashboard(client, tech)
    client.force_login(reviewer)
    page = client.get(page_url).content.decode()
    assert 'id="decision-made"' in page and "Decided: Issue with the Birge-scaled uncertainty" in page
    assert "(change)" in page


def test_the_demos_draft_waits_for_the_reviewers_decision(client, db):
    call_command("load_demo", verbosity=0)
    draft = Calibration.objects.order_by("calibrated_on").last()
    from django.contrib.auth.models import User

    theirs = dashboard(client, User.objects.get(username="reviewer"))
    assert f"Calibration #{draft.pk}" in theirs.split('id="to-decide"')[1].split("</section>")[0]
    assert f"Calibration #{draft.pk}" in dashboard(client, User.objects.get(username="tech")).split(
        'id="waiting-decision"')[1]


def test_a_request_stays_in_the_queue_whatever_the_number_of_newer_calibrations(client, calibration, people,
                                                                                monkeypatch):
    """An outside tester's case: 200 newer calibrations in progress pushed the request out of the queues'
    window of the newest 200."""
    from config import dashboard as queues
    from reports import services

    services.model_check_request(calibration=calibration, user=people["tech"])
    monkeypatch.setattr(queues, "QUEUE_WINDOW", 3)
    for _ in range(4):
        lab.calibration_create(fields={"camera": calibration.camera, "configuration": calibration.configuration},
                               technician=people["tech"], user=people["tech"])
    theirs = dashboard(client, people["reviewer"])
    assert f"Calibration #{calibration.pk}" in theirs.split('id="to-decide"')[1].split("</section>")[0]
    assert f"Calibration #{calibration.pk}" in dashboard(client, people["tech"]).split('id="waiting-decision"')[1]


def test_after_a_later_decision_to_remeasure_a_decision_can_be_asked_again(calibration, people):
    """An outside tester's case: once "Remeasure" replaced "Issue with the Birge-scaled uncertainty", readiness
    blocked, yet asking for a decision was refused as "decided already" (the older decision was counted)."""
    from reports import services as workflow

    workflow.model_check_decide(calibration=calibration, user=people["reviewer"], decision="issue_scaled",
                                cause="The diameters differ on the plate.")
    workflow.model_check_decide(calibration=calibration, user=people["reviewer"], decision="remeasure",
                                cause="On second thought: remeasure plate 1A.")
    request = workflow.model_check_request(calibration=calibration, user=people["tech"], note="remeasured?")
    assert request.kind == WorkflowEvent.Kind.DECISION_REQUESTED
