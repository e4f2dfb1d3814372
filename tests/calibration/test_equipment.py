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
from calibration.selectors import certificate_in_force, equipment_falling_due
from equipment.models import Equipment, EquipmentCertificate
from reports import services
from reports.certification import certified_figures, evaluation_inputs
from reports.readiness import readiness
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

    scan = b"%PDF-1.4 the calibrator's certificate MC-18\n%%EOF"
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
    from equipment.models import CalibratorConfiguration

    calibration = new_calibration(CalibratorConfiguration.objects.get(pk=body["configuration"]), user=people["tech"],
                                  temperature_c=20.0)  # the API's configuration states no expansion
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
    from equipment.models import CalibratorConfiguration

    configuration = CalibratorConfiguration.objects.get(pk=calibrator["configuration"])
    # calibrated 2026-12-02, at 20 degC: the API's configuration states no expansion
    calibration = decided(new_calibration(configuration, user=people["tech"], temperature_c=20.0), people)
    response = api_as(people["tech"]).post(reverse("api-submit", args=[calibration.pk]))
    assert response.status_code == 409
    assert ("the calibrator MC-9 was due for calibration on 2026-11-30, before this calibration's date "
            "2026-12-02") in response.json()["detail"]
    assert [item["key"] for item in response.json()["blocking"]] == ["calibrator_overdue"]


def test_the_comparator_certificate_in_force_is_the_newest_calibrated_by_the_date(db):
    comparator = a_comparator()
    later = lab.equipment_certificate_create(equipment=comparator, file=lab.UploadedFile("a.pdf", b"%PDF-1.7 %%EOF"),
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
    lab.equipment_certificate_create(equipment=thermometer, file=lab.UploadedFile("t.pdf", b"%PDF-1.7 %%EOF"), fields={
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
    assert ("From comparator Zeiss PK 1 s/n PK-1 (evidence: National Metrology Institute certificate NMI-PK-1 "
            "of 2026-01-15): u(r) 0.0035 mm") in text
    settings_group = text.split("From the laboratory's settings (")[1].split(".")[0]
    assert "u(β) " in settings_group


def test_a_certificate_is_refused_at_its_field_and_nothing_is_saved(db):
    thermometer = lab.record_create(model=Equipment, fields={"kind": "thermometer", "name": "Pt100", "serial": "T"})
    good = {"issuer": "NMI", "number": "T-1", "traceability": "ITS-90", "calibrated_on": datetime.date(2026, 1, 1),
            "calibration_due": datetime.date(2027, 1, 1)}
    before = lab_row_counts()
    for fields, file, field in (
            ({**good, "calibration_due": datetime.date(2025, 1, 1)}, b"%PDF-1.7 %%EOF", "calibration_due"),
            ({**good, "scale_ppm": 1.0}, b"%PDF-1.7 %%EOF", "scale_ppm"),  # a thermometer states no comparator figure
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
                           {**form, "file": SimpleUploadedFile("nmi-7.pdf", b"%PDF-1.4 seven %%EOF")})
    assert response.status_code == 400 and "The due date is before the calibration date." in response.content.decode()
    assert not comparator.certificates.exists()
    form["calibration_due"] = (today + datetime.timedelta(days=12)).isoformat()
    response = client.post(reverse("calibration:equipment-certificate-new", args=[comparator.pk]),
                           {**form, "file": SimpleUploadedFile("nmi-7.pdf", b"%PDF-1.4 seven %%EOF")})
    assert response.status_code == 302
    record = comparator.certificates.get()
    download = client.get(reverse("calibration:equipment-certificate-file", args=[comparator.pk, record.pk]))
    assert download.content == b"%PDF-1.4 seven %%EOF" and download["X-Content-SHA256"] == record.sha256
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


PNG = b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + b"\x00" * 17 + b"\x00\x00\x00\x00IEND\xaeB`\x82"


def test_a_certificate_file_is_a_pdf_or_a_scan_by_its_content_and_downloads_as_what_it_is(admin, client):
    """Issue #29, 7: the page says which types it takes; the content decides, not the name; nothing is saved
    for another type; a scan downloads under its own format's extension, whatever it was called."""
    from django.core.files.uploadedfile import SimpleUploadedFile

    comparator = lab.record_create(model=Equipment, fields={"kind": "comparator", "name": "PK", "serial": "PK-8"})
    client.force_login(admin)
    url = reverse("calibration:equipment-certificate-new", args=[comparator.pk])
    page = client.get(comparator.get_absolute_url()).content.decode()
    assert "A PDF, or a scan as PNG, JPEG or TIFF; at most 15 MB." in page and 'accept=".pdf,.png' in page
    today = datetime.date.today()
    form = {"issuer": "NMI", "number": "NMI-8", "traceability": "SI metre", "calibrated_on": today.isoformat(),
            "calibration_due": (today + datetime.timedelta(days=300)).isoformat()}
    before = lab_row_counts()
    for name, content in (("nmi-8.pdf", b"<html><script>alert(1)</script><!-- %PDF-1.7 %%EOF -->"),
                          ("nmi-8.pdf", b"PK\x03\x04"), ("nmi-8.txt", b"a certificate typed as text"),
                          ("nmi-8.hta", b"%PDF")):
        response = client.post(url, {**form, "file": SimpleUploadedFile(name, content)})
        text = response.content.decode()
        assert response.status_code == 400 and f"{name}: the file is not a PDF, or a scan as PNG, JPEG or TIFF" in text
    assert lab_row_counts() == before and not comparator.certificates.exists()
    response = client.post(url, {**form, "file": SimpleUploadedFile("nmi-8.hta", PNG)})
    assert response.status_code == 302
    record = comparator.certificates.get()
    download = client.get(reverse("calibration:equipment-certificate-file", args=[comparator.pk, record.pk]))
    assert download.content == PNG and download["Content-Disposition"].endswith('.png"')
    assert bytes(record.content) == PNG and record.file_name == "nmi-8.hta"  # stored as received
    # a format's magic bytes inside another file are no certificate (an outside tester's cases)
    kind = lab.certificate_file_type
    assert kind(b"<html><script>x</script><!-- %PDF-1.7 --></html>%%EOF") == ""
    assert kind(b"MZ\x90\x00 a program %PDF-1.7 %%EOF") == ""
    assert kind(PNG + b"<?php system($_GET['c']); ?>") == ""
    assert kind(b"%PDF-1.7\n...\n%%EOF\n" + b"\n" * 10) == "pdf"
    assert kind(b"\xff\xd8\xff\xe0 a scan \xff\xd9") == "jpg" and kind(b"\xff\xd8\xff\xe0 cut short") == ""
    assert kind(b"II*\x00\x08\x00\x00\x00 a scan") == "tif" and kind(b"II*\x00\xff\xff\x00\x00") == ""


def test_a_certificate_file_is_stored_whole_up_to_its_limit_and_a_larger_one_is_refused_naming_it(admin, client):
    """An outside tester's case: a 3 MB PDF was cut to 1 MiB (the r-tables' limit) and stored so."""
    from django.core.files.uploadedfile import SimpleUploadedFile

    comparator = lab.record_create(model=Equipment, fields={"kind": "comparator", "name": "PK", "serial": "PK-9"})
    client.force_login(admin)
    url = reverse("calibration:equipment-certificate-new", args=[comparator.pk])
    today = datetime.date.today()
    form = {"issuer": "NMI", "number": "NMI-9", "traceability": "SI metre", "calibrated_on": today.isoformat(),
            "calibration_due": (today + datetime.timedelta(days=300)).isoformat()}
    big = b"%PDF-1.7\n" + b"0" * (3 * 2**20) + b"\n%%EOF\n"
    assert client.post(url, {**form, "file": SimpleUploadedFile("big.pdf", big)}).status_code == 302
    record = comparator.certificates.get()
    assert bytes(record.content) == big and record.sha256 == hashlib.sha256(big).hexdigest()
    too_big = b"%PDF-1.7\n" + b"0" * lab.MAX_EQUIPMENT_CERTIFICATE_BYTES + b"\n%%EOF\n"
    response = client.post(url, {**form, "number": "NMI-10", "file": SimpleUploadedFile("huge.pdf", too_big)})
    assert response.status_code == 400 and "huge.pdf: the file is larger than 15 MB" in response.content.decode()
    assert comparator.certificates.count() == 1


def test_the_calibrators_certificate_file_is_refused_by_content_through_the_api(admin):
    from django.core.files.uploadedfile import SimpleUploadedFile

    before = lab_row_counts()
    with calibrator_file() as file:
        response = api_as(admin).post(reverse("api-calibrators"), {
            "name": "Multicollimator", "serial": "MC-10", "file": file, "calibrated_on": "2026-01-10",
            "calibration_due": "2027-01-10", "certificate_issuer": "Optics Lab GmbH", "certificate_number": "MC-19",
            "certificate_file": SimpleUploadedFile("mc-19.pdf", b"MZ\x90\x00 a program")}, format="multipart")
    [error] = response.json()["errors"]
    assert response.status_code == 400 and error["file"] == "mc-19.pdf"
    assert error["message"].startswith("the calibrator's certificate: the file is not a PDF, or a scan as PNG")
    assert lab_row_counts() == before
