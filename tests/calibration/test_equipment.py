"""Equipment records (ISO/IEC 17025 6.4, 6.5): the calibrator's dates through the API, the comparator and
thermometer with their calibration certificates, what falls due, what overdue equipment blocks, and the
comparator's stated uncertainties in the adjustment's budget, named on the certificate."""

import datetime
import hashlib
import subprocess

import pytest
from django.core.exceptions import ValidationError
from django.urls import reverse
from rest_framework.test import APIClient

from calibration import services as lab
from calibration.certification import certified_figures, evaluation_inputs
from calibration.models import Equipment, EquipmentCertificate
from calibration.readiness import readiness
from calibration.selectors import certificate_in_force, equipment_falling_due
from reports import services
from tests.conftest import lab_row_counts
from tests.factories import LAB_ADMIN, PASSWORD, SEED, a_comparator, accepted, decided, make_user, new_calibration


def api_as(user) -> APIClient:
    api = APIClient()
    api.force_authenticate(user)
    return api


def calibrator_file():
    return (SEED / "calibrator.csv").open("rb")


@pytest.fixture
def admin(db):
    return make_user("labadmin", LAB_ADMIN)


def test_the_calibrator_api_takes_and_shows_its_calibration_dates(admin):
    api = api_as(admin)
    with calibrator_file() as file:
        response = api.post(reverse("api-calibrators"), {
            "name": "Multicollimator", "serial": "MC-9", "file": file, "traceability": "MC report 17",
            "calibrated_on": "2026-01-10", "calibration_due": "2027-01-10"}, format="multipart")
    assert response.status_code == 201, response.content
    body = response.json()
    assert (body["traceability"], body["calibrated_on"], body["calibration_due"]) == (
        "MC report 17", "2026-01-10", "2027-01-10")
    # a new configuration revises them: the calibrator's "update"
    with calibrator_file() as file:
        response = api.post(reverse("api-calibrator-configurations", args=[body["id"]]), {
            "file": file, "traceability": "MC report 18", "calibrated_on": "2027-01-05",
            "calibration_due": "2028-01-05"}, format="multipart")
    assert response.status_code == 201, response.content
    assert response.json()["calibration_due"] == "2028-01-05" and response.json()["configuration"] != \
        body["configuration"]
    assert api.get(reverse("api-calibrator", args=[body["id"]])).json()["calibrated_on"] == "2027-01-05"


def test_the_calibrators_own_certificate_is_kept_as_received_and_printed(admin, people, client, tmp_path):
    from django.core.files.uploadedfile import SimpleUploadedFile

    scan = b"%PDF-1.4 the calibrator's certificate MC-18"
    with calibrator_file() as file:
        body = api_as(admin).post(reverse("api-calibrators"), {
            "name": "Multicollimator", "serial": "MC-9", "file": file, "calibrated_on": "2026-01-10",
            "calibration_due": "2027-01-10", "certificate_issuer": "Optics Lab GmbH", "certificate_number": "MC-18",
            "certificate_file": SimpleUploadedFile("mc-18.pdf", scan)}, format="multipart").json()
    assert (body["certificate_issuer"], body["certificate_number"]) == ("Optics Lab GmbH", "MC-18")
    assert body["certificate_sha256"] == hashlib.sha256(scan).hexdigest()
    client.force_login(people["tech"])
    download = client.get(reverse("calibration:configuration-certificate", args=[body["id"], body["configuration"]]))
    assert download.status_code == 200 and download.content == scan
    from calibration.models import CalibratorConfiguration

    calibration = new_calibration(CalibratorConfiguration.objects.get(pk=body["configuration"]), user=people["tech"])
    certificate = services.certificate_issue(calibration=accepted(calibration, people), user=people["signatory"],
                                             password=PASSWORD)
    path = tmp_path / "c.pdf"
    path.write_bytes(bytes(certificate.pdf))
    text = " ".join(subprocess.run(["pdftotext", str(path), "-"], capture_output=True, check=True,
                                   text=True).stdout.split())
    assert "calibrator's own calibration (Optics Lab GmbH certificate MC-18), dated 2026-01-10, due 2027-01-10" in text


def test_a_due_date_before_the_calibration_is_refused_at_its_field_and_nothing_is_saved(admin):
    before = lab_row_counts()
    with calibrator_file() as file:
        response = api_as(admin).post(reverse("api-calibrators"), {
            "name": "Multicollimator", "serial": "MC-9", "file": file, "calibrated_on": "2026-01-10",
            "calibration_due": "2025-01-10"}, format="multipart")
    assert response.status_code == 400
    assert response.json()["errors"] == [{"file": "calibration_due", "line": None,
                                          "message": "The due date is before the calibrator's calibration date."}]
    assert lab_row_counts() == before


def test_a_calibration_on_an_overdue_calibrator_cannot_be_submitted_through_the_api(admin, people):
    api = api_as(admin)
    with calibrator_file() as file:
        calibrator = api.post(reverse("api-calibrators"), {
            "name": "Multicollimator", "serial": "MC-9", "file": file, "calibrated_on": "2025-11-30",
            "calibration_due": "2026-11-30"}, format="multipart").json()
    from calibration.models import CalibratorConfiguration

    configuration = CalibratorConfiguration.objects.get(pk=calibrator["configuration"])
    calibration = decided(new_calibration(configuration, user=people["tech"]), people)  # calibrated 2026-12-02
    response = api_as(people["tech"]).post(reverse("api-submit", args=[calibration.pk]))
    assert response.status_code == 409
    assert ("the calibrator MC-9 was due for calibration on 2026-11-30, before this calibration's date "
            "2026-12-02") in response.json()["detail"]
    assert [item["key"] for item in response.json()["blocking"]] == ["calibrator_overdue"]


def test_the_comparator_certificate_in_force_is_the_newest_calibrated_by_the_date(db):
    comparator = a_comparator()
    later = lab.equipment_certificate_create(equipment=comparator, file=lab.UploadedFile("2027.pdf", b"%PDF 2027"),
                                             fields={"issuer": "NMI", "number": "NMI-2027", "traceability": "SI",
                                                     "calibrated_on": datetime.date(2027, 1, 10),
                                                     "calibration_due": datetime.date(2028, 1, 10)})
    assert certificate_in_force(comparator, datetime.date(2026, 12, 2)).number == "NMI-PK-1"
    assert certificate_in_force(comparator, datetime.date(2027, 3, 1)) == later
    assert certificate_in_force(comparator, datetime.date(2025, 12, 31)) is None
    assert certificate_in_force(comparator, None) == later


def test_overdue_or_uncalibrated_comparator_and_thermometer_block_and_unrecorded_ones_are_advisory(lab_setup,
                                                                                                  people):
    calibration = decided(new_calibration(lab_setup, user=people["tech"]), people)
    found = readiness(calibration)
    assert {"comparator_unknown", "thermometer_unknown"} <= {item.key for item in found.advisory}
    assert not {item.key for item in found.blocking} & {"comparator_uncalibrated", "thermometer_overdue"}
    thermometer = lab.record_create(model=Equipment, fields={"kind": "thermometer", "name": "Pt100",
                                                             "serial": "T-1"})
    lab.equipment_certificate_create(equipment=thermometer, file=lab.UploadedFile("t.pdf", b"%PDF t"), fields={
        "issuer": "NMI", "number": "T-2025", "traceability": "ITS-90", "calibrated_on": datetime.date(2025, 6, 1),
        "calibration_due": datetime.date(2026, 6, 1)})
    comparator = lab.record_create(model=Equipment, fields={"kind": "comparator", "name": "PK", "serial": "C-0"})
    calibration = lab.record_update(obj=calibration, fields={"comparator": comparator, "thermometer": thermometer})
    found = readiness(calibration)
    assert [item.key for item in found.blocking] == ["comparator_uncalibrated", "thermometer_overdue"]
    assert "the thermometer Pt100 s/n T-1 was due for calibration on 2026-06-01" in found.refusal()
    with pytest.raises(services.WorkflowError, match="has no calibration certificate on 2026-12-02"):
        services.calibration_submit(calibration=calibration, user=people["tech"])


def test_the_comparators_stated_uncertainties_feed_the_budget_and_are_named_on_the_certificate(lab_setup, people,
                                                                                              tmp_path):
    comparator = a_comparator(repeatability_mm=0.0035, scale_ppm=3.0, flatness_mm=0.0012)
    calibration = new_calibration(lab_setup, user=people["tech"], plates=("1A", "2B"))
    _, before, _, _ = evaluation_inputs(calibration)
    calibration = lab.record_update(obj=calibration, fields={"comparator": comparator})
    _, inputs, _, _ = evaluation_inputs(calibration)
    assert (inputs["u_r_mm"], inputs["scale_ppm"], inputs["flatness_mm"]) == (0.0035, 3.0, 0.0012)
    assert inputs["u_beta_deg"] == before["u_beta_deg"] and before["u_r_mm"] != 0.0035
    document = certified_figures(calibration)
    assert document["inputs"]["u_r_mm"] == 0.0035
    certificate = services.certificate_issue(calibration=accepted(calibration, people), user=people["signatory"],
                                             password=PASSWORD)
    path = tmp_path / "c.pdf"
    path.write_bytes(bytes(certificate.pdf))
    text = " ".join(subprocess.run(["pdftotext", str(path), "-"], capture_output=True, check=True,
                                   text=True).stdout.split())
    assert ("Comparator Zeiss PK 1, serial PK-1; calibrated by National Metrology Institute, certificate NMI-PK-1 "
            "of 2026-01-15, due 2027-01-15") in text
    assert ("u(r) 0.0035 mm (comparator Zeiss PK 1 s/n PK-1, National Metrology Institute certificate NMI-PK-1 "
            "of 2026-01-15)") in text
    assert "u(β) " in text and "(the laboratory's stated value (LAB_U_BETA_DEG))" in text


def test_a_certificate_is_refused_at_its_field_and_nothing_is_saved(db):
    thermometer = lab.record_create(model=Equipment, fields={"kind": "thermometer", "name": "Pt100", "serial": "T"})
    good = {"issuer": "NMI", "number": "T-1", "traceability": "ITS-90", "calibrated_on": datetime.date(2026, 1, 1),
            "calibration_due": datetime.date(2027, 1, 1)}
    before = lab_row_counts()
    for fields, file, field in (
            ({**good, "calibration_due": datetime.date(2025, 1, 1)}, b"%PDF", "calibration_due"),
            ({**good, "scale_ppm": 1.0}, b"%PDF", "scale_ppm"),  # a thermometer states no comparator figure
            (good, b"", "file")):
        with pytest.raises(ValidationError) as refused:
            lab.equipment_certificate_create(equipment=thermometer, file=lab.UploadedFile("t.pdf", file),
                                             fields=fields)
        assert field in refused.value.message_dict
    assert lab_row_counts() == before
    assert not EquipmentCertificate.objects.exists()


def test_the_pages_record_equipment_and_its_certificate_and_the_dashboard_lists_what_falls_due(admin, client,
                                                                                               settings):
    client.force_login(admin)
    response = client.post(reverse("calibration:equipment-new"), {"kind": "comparator", "name": "Zeiss PK 1",
                                                                  "serial": "PK-7"})
    comparator = Equipment.objects.get(serial="PK-7")
    assert response.status_code == 302 and response.url == comparator.get_absolute_url()
    today = datetime.date.today()
    form = {"issuer": "NMI", "number": "NMI-7", "traceability": "SI metre", "calibrated_on": today.isoformat(),
            "calibration_due": (today - datetime.timedelta(days=1)).isoformat(), "repeatability_mm": "0.002"}
    from django.core.files.uploadedfile import SimpleUploadedFile

    response = client.post(reverse("calibration:equipment-certificate-new", args=[comparator.pk]),
                           {**form, "file": SimpleUploadedFile("nmi-7.pdf", b"%PDF-1.4 seven")})
    assert response.status_code == 400 and "The due date is before the calibration date." in response.content.decode()
    assert not comparator.certificates.exists()
    form["calibration_due"] = (today + datetime.timedelta(days=12)).isoformat()
    response = client.post(reverse("calibration:equipment-certificate-new", args=[comparator.pk]),
                           {**form, "file": SimpleUploadedFile("nmi-7.pdf", b"%PDF-1.4 seven")})
    assert response.status_code == 302
    record = comparator.certificates.get()
    download = client.get(reverse("calibration:equipment-certificate-file", args=[comparator.pk, record.pk]))
    assert download.content == b"%PDF-1.4 seven" and download["X-Content-SHA256"] == record.sha256
    due = equipment_falling_due(today)
    assert [(row["item"], row["days"]) for row in due] == [(comparator, 12)]
    page = client.get(reverse("dashboard")).content.decode()
    assert "Equipment falling due within 30 days" in page and "in 12 days" in page
    assert equipment_falling_due(today - datetime.timedelta(days=60)) == []


def test_a_thermometer_is_not_a_comparator(lab_setup, people):
    calibration = new_calibration(lab_setup, user=people["tech"], upload=False)
    thermometer = lab.record_create(model=Equipment, fields={"kind": "thermometer", "name": "Pt100", "serial": "T"})
    with pytest.raises(ValidationError, match="is a thermometer, not a comparator"):
        lab.record_update(obj=calibration, fields={"comparator": thermometer})
