"""One person never changes, reviews and signs the same calibration (issue #29, 4): whoever opens a revision,
or edits the calibration, its conditions, parameters or specification, is a contributor, and a contributor
neither decides on the model check, nor reviews, nor signs; a reviewer does not sign what they accepted."""

import re

import pytest

from calibration import services as lab
from reports import services
from tests.factories import PASSWORD, REVIEWER, SIGNATORY, TECHNICIAN, accepted, decided, issue, make_user

REASON = "The temperature was typed wrong; the log says 20.5 °C."


def test_one_account_with_every_role_cannot_take_a_revision_through_alone(calibration, people):
    """The outsider's case: Technician, Reviewer and Signatory in one account, given by an honest second
    administrator. It opens a revision, changes its temperature, and then may not decide, review or sign."""
    certificate = issue(calibration, people)
    alone = make_user("alone", TECHNICIAN, REVIEWER, SIGNATORY)
    revision = services.amendment_open(certificate=certificate, user=alone, reason=REASON)
    lab.record_update(obj=revision, fields={"temperature_c": 35.0}, user=alone)
    with pytest.raises(services.WorkflowError, match="another reviewer must decide"):
        services.model_check_decide(calibration=revision, user=alone, decision="issue_scaled",
                                    cause="the residual is the same on both plates")
    services.model_check_decide(calibration=revision, user=people["reviewer"], decision="issue_scaled",
                                cause="the residual is the same on both plates")
    services.calibration_submit(calibration=revision, user=alone)
    with pytest.raises(services.WorkflowError, match="another reviewer must review it"):
        services.calibration_review(calibration=revision, user=alone, accept=True)
    services.calibration_review(calibration=revision, user=people["reviewer"], accept=True)
    with pytest.raises(services.WorkflowError, match="another signatory must sign it"):
        services.certificate_issue(calibration=revision, user=alone, password=PASSWORD)
    revision.refresh_from_db()
    assert revision.status == "accepted" and not revision.certificates.exists()
    services.certificate_issue(calibration=revision, user=people["signatory"], password=PASSWORD)


def test_an_editor_of_the_calibration_or_its_specification_may_not_review_it(calibration, people):
    for what, change in (
            ("conditions", lambda user: lab.record_update(obj=calibration, fields={"shutter": "Aerotop"}, user=user)),
            ("specification", lambda user: lab.specification_record(calibration=calibration, user=user, fields={
                "rule": "simple", "agreed_with": "ops@example.org", "cfl_max_mm": 154.0}))):
        editor = make_user(f"editor-{what}", TECHNICIAN, REVIEWER)
        change(editor)
        decided(calibration, people)
        if calibration.status != "submitted":
            services.calibration_submit(calibration=calibration, user=people["tech"])
        with pytest.raises(services.WorkflowError, match="another reviewer must review it"):
            services.calibration_review(calibration=calibration, user=editor, accept=True)
        services.calibration_review(calibration=calibration, user=people["reviewer"], accept=False,
                                    comment="back to the technician")
        calibration.refresh_from_db()


def test_the_reviewer_who_accepted_does_not_sign(calibration, people):
    both = make_user("reviews-and-signs", REVIEWER, SIGNATORY)
    decided(calibration, people)
    services.calibration_submit(calibration=calibration, user=people["tech"])
    services.calibration_review(calibration=calibration, user=both, accept=True)
    with pytest.raises(services.WorkflowError, match="You reviewed this calibration"):
        services.certificate_issue(calibration=calibration, user=both, password=PASSWORD)
    assert not calibration.certificates.exists()
    services.certificate_issue(calibration=calibration, user=people["signatory"], password=PASSWORD)


def test_the_technician_who_opened_it_is_a_contributor_even_before_any_upload(calibration, people):
    from reports import abilities

    opener = make_user("opener", TECHNICIAN, SIGNATORY)
    fresh = lab.calibration_create(fields={"camera": calibration.camera, "configuration": calibration.configuration},
                                   technician=opener, user=opener)
    assert opener.pk in abilities.contributors(fresh)
    accepted(calibration, people)
    assert abilities.issue(people["signatory"], calibration)


def test_the_reviewer_of_a_revision_sees_what_it_changes(client, calibration, people):
    certificate = issue(calibration, people)
    revision = services.amendment_open(certificate=certificate, user=people["tech"], reason=REASON)
    lab.record_update(obj=revision, fields={"temperature_c": 35.0}, user=people["tech"])
    client.force_login(people["reviewer"])
    page = client.get(revision.get_absolute_url()).content.decode()
    at = page.index('id="revision-changes"')
    shown = " ".join(page[at:at + 4000].split())
    assert f"What this revision changes against {certificate.number} revision 0" in shown
    assert "Temperature (°C) 20.5 → 35.0" in shown


def test_a_workflow_step_through_the_pages_makes_no_one_a_contributor(client, calibration, people):
    """Sending back and accepting save the calibration's status, which its history records with the user;
    a reviewer who sent it back still reviews it, and a signatory is not made a contributor by the steps."""
    from django.urls import reverse

    from reports import abilities

    decided(calibration, people)
    services.calibration_submit(calibration=calibration, user=people["tech"])
    client.force_login(people["reviewer"])
    client.post(reverse("reports:review", args=[calibration.pk]), {"decision": "return", "comment": "check 2B"})
    calibration.refresh_from_db()
    assert calibration.status == "in_progress"
    assert abilities.contributors(calibration) == {people["tech"].pk}
    services.calibration_submit(calibration=calibration, user=people["tech"])
    client.post(reverse("reports:review", args=[calibration.pk]), {"decision": "accept", "comment": "fine"})
    calibration.refresh_from_db()
    assert calibration.status == "accepted" and abilities.issue(people["signatory"], calibration)


@pytest.mark.parametrize("insider", ["status set to accepted", "acceptance planted", "acceptance edited"])
def test_an_issue_rests_on_an_acceptance_the_audit_log_sealed(calibration, people, insider):
    """An insider with SQL sets an in-progress calibration to accepted (with a planted decision), or plants
    or edits an acceptance: the honest signatory's issue is refused (issue #29, 6)."""
    from calibration.models import Calibration
    from reports.models import WorkflowEvent

    decided(calibration, people)
    if insider == "status set to accepted":
        Calibration.objects.filter(pk=calibration.pk).update(status="accepted")
        expected = "has no acceptance in review"
    elif insider == "acceptance planted":
        Calibration.objects.filter(pk=calibration.pk).update(status="accepted")
        WorkflowEvent.objects.bulk_create([WorkflowEvent(calibration=calibration, kind="accepted",
                                                         user=people["reviewer"])])  # no signal, no seal
        expected = "differs from what the audit log sealed"
    else:
        accepted(calibration, people)
        WorkflowEvent.objects.filter(calibration=calibration, kind="accepted").update(user=people["tech"])
        expected = "its acceptance in review differs from what the audit log sealed (user_id)"
    calibration.refresh_from_db()
    with pytest.raises(services.WorkflowError, match=re.escape(expected)):
        services.certificate_issue(calibration=calibration, user=people["signatory"], password=PASSWORD)
    assert not calibration.certificates.exists()


def _a_new_comparator_certificate(comparator, user):
    import datetime

    lab.equipment_certificate_create(equipment=comparator, user=user, file=lab.UploadedFile(
        "PK-1-2026b.pdf", b"%PDF-1.4 a later certificate %%EOF"), fields={
        "issuer": "National Metrology Institute", "number": "NMI-PK-1-b", "traceability": "to the SI metre",
        "calibrated_on": datetime.date(2026, 6, 1), "calibration_due": datetime.date(2027, 6, 1),
        "repeatability_mm": 0.02})


def test_what_is_issued_is_the_evaluation_the_reviewer_accepted(calibration, people):
    """An outside tester's case: after acceptance a comparator certificate with u(r) 0.02 mm was recorded,
    the figures changed (U(CFL) 4.9 to 21.7 µm), and they were issued unreviewed."""
    from tests.factories import a_comparator

    comparator = a_comparator()
    lab.record_update(obj=calibration, fields={"comparator": comparator}, user=people["tech"])
    accepted(calibration, people)
    _a_new_comparator_certificate(comparator, people["tech"])
    with pytest.raises(services.WorkflowError, match="no longer those the reviewer accepted"):
        services.certificate_issue(calibration=calibration, user=people["signatory"], password=PASSWORD)
    assert not calibration.certificates.exists()


def test_an_administrative_amendment_changes_no_result_or_is_refused(calibration, people):
    from tests.factories import a_comparator

    comparator = a_comparator()
    lab.record_update(obj=calibration, fields={"comparator": comparator}, user=people["tech"])
    certificate = issue(calibration, people)
    _a_new_comparator_certificate(comparator, people["tech"])
    with pytest.raises(services.WorkflowError, match="figures would change"):
        services.certificate_amend(certificate=certificate, user=people["signatory"], password=PASSWORD,
                                   reason="the customer's address")
    assert certificate.calibration.certificates.count() == 1


def test_a_contributor_or_an_editor_of_the_camera_signs_no_amendment(calibration, people):
    certificate = issue(calibration, people)
    tech_signs = make_user("tech-signs", TECHNICIAN, SIGNATORY)
    lab.record_update(obj=calibration.camera.customer, fields={"name": "Renamed Ltd"}, user=tech_signs)
    with pytest.raises(services.WorkflowError, match="changed the camera or customer records"):
        services.certificate_amend(certificate=certificate, user=tech_signs, password=PASSWORD, reason="renamed")
    from tests.factories import grant

    grant(people["tech"], SIGNATORY)  # who measured it, a signatory too
    with pytest.raises(services.WorkflowError, match="another signatory must sign its amendment"):
        services.certificate_amend(certificate=certificate, user=people["tech"], password=PASSWORD, reason="x")
    services.certificate_amend(certificate=certificate, user=people["signatory"], password=PASSWORD,
                               reason="the customer's new name")


def test_a_revisions_change_list_names_a_change_of_camera_and_of_the_uncertainty(calibration, people):
    """An outside tester's case: a revision moved to another camera showed its reviewer no change."""
    from calibration.models import Camera
    from reports.selectors import amendment_changes
    from tests.factories import new_camera

    certificate = issue(calibration, people)
    revision = services.amendment_open(certificate=certificate, user=people["tech"], reason=REASON)
    other = new_camera(serial="OTHER-9")
    lab.record_update(obj=revision, fields={"camera": other}, user=people["tech"])
    revision = type(revision).objects.get(pk=revision.pk)
    document = dict(certificate.certified.result)
    document["cfl_mm"] = {**document["cfl_mm"], "expanded_uncertainty": document["cfl_mm"]["expanded_uncertainty"]
                          * 2}
    changes = amendment_changes(certificate, revision, document)
    assert {"label": "Camera", "old": str(calibration.camera), "new": str(Camera.objects.get(pk=other.pk))} in \
        changes["conditions"]
    assert any(row["label"] == "U(CFL), 95 %" for row in changes["figures"])


def test_the_reviewer_who_decided_on_the_model_check_does_not_sign(calibration, people):
    """The decision on a failed check is review work: its decider, a signatory too, does not sign."""
    decider = make_user("decides-and-signs", REVIEWER, SIGNATORY)
    services.model_check_decide(calibration=calibration, user=decider, decision="issue_scaled",
                                cause="the residual is the same on both plates")
    services.calibration_submit(calibration=calibration, user=people["tech"])
    services.calibration_review(calibration=calibration, user=people["reviewer"], accept=True)
    with pytest.raises(services.WorkflowError, match="decided on its model check"):
        services.certificate_issue(calibration=calibration, user=decider, password=PASSWORD)
    assert not calibration.certificates.exists()
    services.certificate_issue(calibration=calibration, user=people["signatory"], password=PASSWORD)


def test_who_reviewed_a_calibration_does_not_sign_its_revision(calibration, people):
    """An outside tester's case: the reviewer who decided on the model check of CAL-…-0001, given Signatory,
    signed its revision 1 (a revision re-certifies what they reviewed)."""
    certificate = issue(calibration, people)
    reviewer = people["reviewer"]
    from tests.factories import grant

    grant(reviewer, SIGNATORY)
    revision = services.amendment_open(certificate=certificate, user=people["tech"], reason=REASON)
    other = make_user("second-reviewer", REVIEWER)
    services.model_check_decide(calibration=revision, user=other, decision="issue_scaled",
                                cause="the residual is the same on both plates")
    services.calibration_submit(calibration=revision, user=people["tech"])
    services.calibration_review(calibration=revision, user=other, accept=True)
    with pytest.raises(services.WorkflowError, match="You reviewed this calibration"):
        services.certificate_issue(calibration=revision, user=reviewer, password=PASSWORD)
    assert not revision.certificates.exists()
    services.certificate_issue(calibration=revision, user=people["signatory"], password=PASSWORD)
