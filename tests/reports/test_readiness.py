"""The readiness gate: what blocks Submit, Accept and Issue, the reviewer's decision on a failed model
check, and the specimen mark of a demo laboratory (ISO/IEC 17025 7.7)."""

import datetime
import re
import subprocess

import pytest
from django.urls import reverse
from django.utils.html import escape
from rest_framework.test import APIClient

from calibration import services as lab
from calibration.models import Calibration, ModelCheckDecision
from equipment.models import CalibratorConfiguration, Equipment
from reports import services
from reports.readiness import readiness
from tests.factories import PASSWORD, SEED_DECISION, a_comparator, decided, new_calibration


def keys(calibration, blocking=True):
    found = readiness(calibration)
    return [item.key for item in (found.blocking if blocking else found.advisory)]


def pdf_text(pdf: bytes, tmp_path) -> str:
    path = tmp_path / "certificate.pdf"
    path.write_bytes(pdf)
    return " ".join(subprocess.run(["pdftotext", str(path), "-"], capture_output=True, check=True,
                                   text=True).stdout.split())


def test_two_plates_with_the_same_rtables_cannot_be_submitted(lab_setup, seed_dir, people):
    calibration = new_calibration(lab_setup, seed_dir, people["tech"], plates=("1A", "3A"))  # 3A: 1A's files
    decided(calibration, people)
    found = readiness(calibration)
    assert [item.key for item in found.blocking] == ["repeated_rtables", "repeated_rtables"]
    assert "plate 3A repeats plate 1A's r-tables (I-II, the same file)" in found.refusal()
    api = APIClient()
    api.force_authenticate(people["tech"])
    response = api.post(reverse("api-submit", args=[calibration.pk]))
    assert response.status_code == 409 and "plate 3A repeats plate 1A's r-tables" in response.json()["detail"]
    assert {item["key"] for item in response.json()["blocking"]} == {"repeated_rtables"}
    calibration.refresh_from_db()
    assert calibration.status == Calibration.Status.IN_PROGRESS


def test_the_same_values_in_another_file_are_a_repeat_too(lab_setup, seed_dir, people, tmp_path):
    """Plate 3A's files are 1A's rewritten (trailing zeros, another order): other bytes, the same r."""
    calibration = new_calibration(lab_setup, seed_dir, people["tech"], plates=("1A",))
    plate = lab.plate_create(calibration=calibration, label="3A", orientation_deg=0.0, user=people["tech"])
    files = []
    for name in ("I-II.csv", "III-IV.csv"):
        header, *rows = (seed_dir / name).read_text().splitlines()
        rewritten = [f"{bank},{beta},{float(r):.4f}" for bank, beta, r in (row.split(",") for row in reversed(rows))]
        files.append(lab.UploadedFile(name, ("\n".join([header, *rewritten]) + "\n").encode()))
    lab.rtables_upload(plate=plate, files=files, user=people["tech"])
    assert "plate 3A repeats plate 1A's r-tables (I-II, the same values)" in readiness(calibration).refusal()


def test_a_plate_whose_diameters_carry_one_table_is_refused(lab_setup, seed_dir, people):
    calibration = new_calibration(lab_setup, seed_dir, people["tech"], plates=("1A",))
    banks = {"I": "III", "II": "IV"}
    lines = (seed_dir / "I-II.csv").read_text().splitlines()
    text = "\n".join([lines[0]] + [banks[line.split(",")[0]] + line[line.index(","):] for line in lines[1:]]) + "\n"
    plate = calibration.plates.get(label="1A")
    lab.rtables_upload(plate=plate, files=[lab.UploadedFile("III-IV.csv", text.encode())], user=people["tech"])
    assert "plate 1A: diameter III-IV repeats diameter I-II (the same values)" in readiness(calibration).refusal()


# Each blocking item, made to stand once the calibration has reached the step: it refuses that step.
def _overdue(calibration, settings):
    CalibratorConfiguration.objects.filter(pk=calibration.configuration_id).update(
        calibration_due=calibration.calibrated_on - datetime.timedelta(days=1))
    calibration.configuration.refresh_from_db()


def _undecided(calibration, settings):
    ModelCheckDecision.objects.filter(calibration=calibration).delete()


def _placeholder(calibration, settings):
    settings.LAB_DEMO, settings.LAB_ADDRESS = False, settings.LAB_DEMO_ADDRESS


def _other_parameters(calibration, settings):
    Calibration.objects.filter(pk=calibration.pk).update(fit_min_deg=22.5)


def _comparator_overdue(calibration, settings):
    """The comparator used, whose certificate (2026-01-15 to 2027-01-15) was past due on the calibration's date."""
    Calibration.objects.filter(pk=calibration.pk).update(comparator=a_comparator(), calibrated_on=datetime.date(
        2027, 2, 1))


def _thermometer_uncalibrated(calibration, settings):
    thermometer = lab.record_create(model=Equipment, fields={"kind": "thermometer", "name": "Pt100", "serial": "T"})
    Calibration.objects.filter(pk=calibration.pk).update(thermometer=thermometer)


def _date_missing(calibration, settings):
    """An edit page once saved the dates empty: then no equipment was ever overdue."""
    Calibration.objects.filter(pk=calibration.pk).update(calibrated_on=None, comparator=a_comparator())


BLOCKERS = {"calibrator_overdue": _overdue, "calibration_date_missing": _date_missing, "model_check_failed": _undecided,
            "laboratory_placeholder": _placeholder, "other_parameters": _other_parameters,
            "comparator_overdue": _comparator_overdue, "thermometer_uncalibrated": _thermometer_uncalibrated}


@pytest.mark.parametrize("step", ["submit", "accept", "issue"])
@pytest.mark.parametrize("blocker", sorted(BLOCKERS))
def test_each_blocking_item_refuses_each_step(calibration, people, settings, blocker, step):
    decided(calibration, people)
    if step in ("accept", "issue"):
        services.calibration_submit(calibration=calibration, user=people["tech"])
    if step == "issue":
        services.calibration_review(calibration=calibration, user=people["reviewer"], accept=True)
    BLOCKERS[blocker](calibration, settings)
    calibration.refresh_from_db()
    assert blocker in keys(calibration)
    status = calibration.status
    with pytest.raises(services.WorkflowError, match="Not ready: ") as refused:
        if step == "submit":
            services.calibration_submit(calibration=calibration, user=people["tech"])
        elif step == "accept":
            services.calibration_review(calibration=calibration, user=people["reviewer"], accept=True)
        else:
            services.certificate_issue(calibration=calibration, user=people["signatory"], password=PASSWORD)
    assert blocker in [item.key for item in refused.value.items]
    calibration.refresh_from_db()
    assert calibration.status == status and calibration.certificates.count() == 0


def test_a_calibrator_due_after_the_calibration_and_one_without_a_date(calibration, people):
    assert "calibrator_due_unknown" not in keys(calibration) + keys(calibration, False)  # due 2027-01-10
    CalibratorConfiguration.objects.filter(pk=calibration.configuration_id).update(calibration_due=None)
    calibration.configuration.refresh_from_db()
    assert "calibrator_due_unknown" in keys(calibration)  # no date: not shown in calibration, it blocks (#31, 1)
    CalibratorConfiguration.objects.filter(pk=calibration.configuration_id).update(
        calibration_due=calibration.calibrated_on)
    calibration.configuration.refresh_from_db()
    assert "calibrator_overdue" not in keys(calibration) and "calibrator_due_unknown" not in keys(calibration, False)


def accepted_only(calibration, people):
    services.calibration_review(calibration=calibration, user=people["reviewer"], accept=True)
    calibration.refresh_from_db()
    return calibration


def test_the_advisories_are_shown_and_block_nothing(calibration, people, tmp_path):
    advisory = keys(calibration, blocking=False)
    assert {"no_fiducials", "conditions_incomplete", "one_orientation"} <= set(advisory)
    decided(calibration, people)
    assert readiness(calibration).ready
    services.calibration_submit(calibration=calibration, user=people["tech"])
    # each advisory quotes what the certificate will print (#31, 11: one wording), and the certificate does
    reasons = {item.key: item.reason for item in readiness(calibration).advisory}
    certificate = services.certificate_issue(calibration=accepted_only(calibration, people),
                                             user=people["signatory"], password=PASSWORD)
    path = tmp_path / "advisories.pdf"
    path.write_bytes(bytes(certificate.pdf))
    text = " ".join(subprocess.run(["pdftotext", str(path), "-"], capture_output=True, check=True,
                                   text=True).stdout.split())
    for key in ("no_fiducials", "one_orientation"):
        quoted = reasons[key].split("“", 1)[1].rstrip("”")
        assert quoted in text, (key, quoted)


def test_the_reviewers_decision_is_bound_to_the_evaluation_and_printed(calibration, people, settings, tmp_path):
    with pytest.raises(services.WorkflowError, match="Say what the residuals show"):
        services.model_check_decide(calibration=calibration, user=people["reviewer"], cause=" ", decision="refit")
    with pytest.raises(services.WorkflowError, match="Only a reviewer"):
        services.model_check_decide(calibration=calibration, user=people["tech"], cause="x", decision="refit")
    # "remeasure" is a decision that keeps it blocked; "issue with the Birge-scaled uncertainty" lets it go on
    services.model_check_decide(calibration=calibration, user=people["reviewer"], cause="plate 1A looks off",
                                decision="remeasure")
    assert "model_check_failed" in keys(calibration)
    assert "decided “Remeasure”" in readiness(calibration).refusal()
    decided(calibration, people)
    assert "model_check_failed" not in keys(calibration)
    # other inputs are another evaluation, which needs its own decision
    Calibration.objects.filter(pk=calibration.pk).update(cfl_criterion="least-squares")
    calibration.refresh_from_db()
    lab.plate_reduce(plate=calibration.plates.get(), user=people["tech"], fit_min_deg=20.0,
                     cfl_criterion="least-squares")
    assert "model_check_failed" in keys(calibration)
    decided(calibration, people)
    services.calibration_submit(calibration=calibration, user=people["tech"])
    services.calibration_review(calibration=calibration, user=people["reviewer"], accept=True)
    certificate = services.certificate_issue(calibration=calibration, user=people["signatory"], password=PASSWORD)
    text = pdf_text(bytes(certificate.pdf), tmp_path)
    assert "Reviewer's decision" in text and "Issue with the Birge-scaled uncertainty" in text
    assert SEED_DECISION.split(":")[0] in text


def test_a_contributor_may_not_decide(lab_setup, seed_dir, people):
    calibration = new_calibration(lab_setup, seed_dir, people["both"])
    with pytest.raises(services.WorkflowError, match="another reviewer must decide"):
        services.model_check_decide(calibration=calibration, user=people["both"], cause="x", decision="refit")


def test_a_demo_laboratorys_certificate_says_specimen_and_a_real_one_does_not(calibration, people, settings,
                                                                               tmp_path):
    decided(calibration, people)
    services.calibration_submit(calibration=calibration, user=people["tech"])
    services.calibration_review(calibration=calibration, user=people["reviewer"], accept=True)
    settings.LAB_DEMO = True
    demo = services.certificate_issue(calibration=calibration, user=people["signatory"], password=PASSWORD)
    assert "SPECIMEN — issued by a demonstration laboratory" in pdf_text(bytes(demo.pdf), tmp_path)
    settings.LAB_DEMO, settings.LAB_ADDRESS = False, "2 Optics Way, Calibration City"
    real = services.certificate_amend(certificate=demo, user=people["signatory"], password=PASSWORD,
                                      reason="The laboratory's address")
    assert "SPECIMEN" not in pdf_text(bytes(real.pdf), tmp_path)


def test_the_api_and_the_page_show_the_readiness(calibration, people, client):
    api = APIClient()
    api.force_authenticate(people["tech"])
    document = api.get(reverse("api-calibration", args=[calibration.pk])).json()["readiness"]
    assert document["ready"] is False and [item["key"] for item in document["blocking"]] == ["model_check_failed"]
    assert {"key", "blocking", "reason", "fix"} == set(document["blocking"][0])
    client.force_login(people["reviewer"])
    page = client.get(calibration.get_absolute_url()).content.decode()
    assert page.index('id="readiness"') < page.index('id="certified"')
    assert "Record the decision" in page and 'name="cause"' in page
    client.force_login(people["tech"])
    page = client.get(calibration.get_absolute_url()).content.decode()
    assert "Record the decision" not in page
    # #31, 11: Submit disabled while an item blocks it, saying how many; each reason one sentence
    box = page[page.index('id="readiness"'):page.index('</div>', page.index('id="readiness"'))]
    assert "Not ready: 1 item blocks submission." in box
    assert re.search(r'<button type="submit" disabled aria-describedby="submit-blocked">Submit for review</button> '
                     r'<span class="small" id="submit-blocked">1 item blocks submission', page)
    reason, fix = (escape(document["blocking"][0][key]) for key in ("reason", "fix"))
    assert f"<strong>{reason[0].upper()}{reason[1:].rstrip('.')}.</strong>" in box
    assert f"Fix: {fix[0].upper()}{fix[1:].rstrip('.')}." in box and ".." not in box.replace("...", "")


def test_the_demo_issues_its_certificate_with_a_recorded_decision_and_leaves_the_draft_undecided(db):
    from django.core.management import call_command

    call_command("load_demo", verbosity=0)
    issued, draft = Calibration.objects.order_by("calibrated_on")
    assert issued.model_check_decisions.get().decision == "issue_scaled"
    assert "model_check_failed" in keys(draft)


def test_banks_swapped_in_one_row_are_named_and_block_the_submission(client, plate, people, seed_dir):
    """Issue #22, 5: banks I and II swapped at 30 degrees were accepted, and moved epsilon 0.2549 -> 0.1265."""
    rows = (seed_dir / "I-II.csv").read_text().splitlines()
    at_30 = {bank: next(i for i, row in enumerate(rows) if row.startswith(f"{bank},30,")) for bank in ("I", "II")}
    r_first, r_second = (rows[at_30[bank]].rsplit(",", 1)[1] for bank in ("I", "II"))
    rows[at_30["I"]], rows[at_30["II"]] = f"I,30,{r_second}", f"II,30,{r_first}"
    lab.rtables_upload(plate=plate, user=people["tech"], files=[
        lab.UploadedFile("I-II.csv", ("\n".join(rows) + "\n").encode()),
        lab.UploadedFile("III-IV.csv", (seed_dir / "III-IV.csv").read_bytes())])
    calibration = plate.calibration
    decided(calibration, people)
    found = readiness(calibration)
    assert [item.key for item in found.blocking] == ["swapped_rows"]
    assert "plate 1A: the r of banks I and II look swapped in I-II.csv at 30°" in found.refusal()
    client.force_login(people["tech"])
    html = client.get(plate.get_absolute_url()).content.decode()
    assert "Banks I and II look swapped</strong> in I-II.csv at 30°" in html and html.count(">swapped?<") == 1
    with pytest.raises(services.WorkflowError, match="look swapped"):
        services.calibration_submit(calibration=calibration, user=people["tech"])
