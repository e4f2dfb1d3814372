import datetime

import pytest
from django.contrib.auth.models import Group, User

from calibration import services as lab
from calibration.models import Calibration, Calibrator, Camera, Customer, Plate
from reports import services
from reports.models import CustomerMembership

PASSWORD = "sign-here-2026"


def make_user(name, *groups):
    user = User.objects.create_user(name, password=PASSWORD, first_name=name.capitalize(), last_name="Tester")
    for group in groups:
        user.groups.add(Group.objects.get_or_create(name=group)[0])
    return user


@pytest.fixture
def people(db):
    return {
        "tech": make_user("tech", "Technician"),
        "reviewer": make_user("reviewer", "Reviewer"),
        "signatory": make_user("signatory", "Signatory"),
        "both": make_user("both", "Technician", "Reviewer"),
    }


@pytest.fixture
def lab_setup(db, seed_dir, people):
    calibrator = Calibrator.objects.create(name="Seed calibrator", serial="SEED-R")
    configuration = lab.calibrator_configuration_create(
        calibrator=calibrator, file=lab.UploadedFile("calibrator.csv", (seed_dir / "calibrator.csv").read_bytes()),
        traceability="Calibration report MC-2025-17",
    )
    return configuration


def new_calibration(configuration, seed_dir, user, *, customer_name="Aero Survey", serial="4711", plates=("1A",)):
    customer, _ = Customer.objects.get_or_create(name=customer_name)
    camera, _ = Camera.objects.get_or_create(customer=customer, make="Wild", model="RC8", serial=serial,
                                             defaults={"nominal_focal_length_mm": "152.400"})
    calibration = Calibration.objects.create(camera=camera, configuration=configuration, technician=user,
                                             received_on=datetime.date(2026, 12, 1),
                                             calibrated_on=datetime.date(2026, 12, 2), temperature_c=20.5)
    for label in plates:
        plate = Plate.objects.create(calibration=calibration, label=label,
                                     orientation_deg=180.0 if label.endswith("B") else 0.0)
        lab.rtables_upload(plate=plate, user=user, files=[
            lab.UploadedFile(name, (seed_dir / name).read_bytes()) for name in ("I-II.csv", "III-IV.csv")])
    return calibration


def accepted(calibration, people):
    services.calibration_submit(calibration=calibration, user=people["tech"])
    services.calibration_review(calibration=calibration, user=people["reviewer"], accept=True)
    calibration.refresh_from_db()
    return calibration


@pytest.fixture
def calibration(lab_setup, seed_dir, people):
    return new_calibration(lab_setup, seed_dir, people["tech"])


@pytest.fixture
def issued(calibration, people):
    return services.certificate_issue(calibration=accepted(calibration, people), user=people["signatory"],
                                      password=PASSWORD)


@pytest.fixture
def customer_user(issued):
    user = make_user("client", "Customer")
    CustomerMembership.objects.create(user=user, customer=issued.calibration.camera.customer)
    return user
