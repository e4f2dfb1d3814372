"""What a calibration in progress keeps while it is worked on (issue 12, 1-3): its configuration once reduced,
each certificate with its customer, a stored file's name (apart from tests/reports/test_integrity.py, whose
tests share one issued certificate)."""

import pytest
from django.urls import reverse

from calibration import services as lab
from calibration.models import Plate
from reports import services
from reports.models import Certificate
from tests.factories import PASSWORD, decided, new_calibration


def test_the_configuration_of_a_calibration_with_reductions_cannot_change(client, calibration, people, seed_dir):
    other = lab.calibrator_configuration_create(
        calibrator=calibration.configuration.calibrator,
        file=lab.UploadedFile("calibrator.csv", (seed_dir / "calibrator.csv").read_bytes()))
    client.force_login(people["tech"])
    response = client.post(reverse("calibration:calibration-edit", args=[calibration.pk]), {
        "camera": calibration.camera_id, "configuration": other.pk, "cfl_criterion": "balanced",
        "fit_min_deg": "20"})
    assert response.status_code == 400
    assert "has reduced plates: its calibrator configuration cannot change" in response.content.decode()
    calibration.refresh_from_db()
    assert calibration.configuration_id != other.pk


def test_a_two_customer_world_keeps_each_certificate_with_its_customer(lab_setup, seed_dir, people):
    first = new_calibration(lab_setup, seed_dir, people["tech"], customer_name="A Survey", serial="A-1")
    assert Certificate.objects.count() == 0
    decided(first, people)
    services.calibration_submit(calibration=first, user=people["tech"])
    services.calibration_review(calibration=first, user=people["reviewer"], accept=True)
    certificate = services.certificate_issue(calibration=first, user=people["signatory"], password=PASSWORD)
    assert certificate.customer.name == "A Survey" and certificate.snapshot["customer"]["name"] == "A Survey"


def test_a_file_with_an_absurd_extension_is_stored_under_a_known_one(plate_files, people, seed_dir):
    plate, files = plate_files
    odd = lab.UploadedFile("I-II." + "c" * 200, files[0].content)
    lab.rtables_upload(plate=plate, files=[odd, files[1]], user=people["tech"])
    stored = plate.rtables.get(diameter="I-II")
    assert stored.file_name == odd.name and stored.stored_as.endswith(".bin")


@pytest.fixture
def plate_files(lab_setup, seed_dir, people):
    calibration = new_calibration(lab_setup, seed_dir, people["tech"], plates=())
    plate = Plate.objects.create(calibration=calibration, label="1A")
    return plate, [lab.UploadedFile(n, (seed_dir / n).read_bytes()) for n in ("I-II.csv", "III-IV.csv")]
