import datetime

import pytest
from django.contrib.auth.models import Group, User

from calibration import services
from calibration.models import Calibration, Calibrator, Camera, Customer, Plate


@pytest.fixture
def technician(db):
    user = User.objects.create_user("tech", password="calibrate-test-pw")
    user.groups.add(Group.objects.get_or_create(name="Technician")[0])
    return user


@pytest.fixture
def configuration(db, seed_dir, technician):
    calibrator = Calibrator.objects.create(name="Seed calibrator", serial="SEED-1")
    return services.calibrator_configuration_create(
        calibrator=calibrator,
        file=services.UploadedFile("calibrator.csv", (seed_dir / "calibrator.csv").read_bytes()),
        user=technician,
    )


@pytest.fixture
def plate(db, configuration, technician):
    customer = Customer.objects.create(name="Survey Co")
    camera = Camera.objects.create(customer=customer, make="Make", model="Model", serial="S1",
                                   nominal_focal_length_mm="152.400")
    calibration = Calibration.objects.create(camera=camera, configuration=configuration, technician=technician,
                                             calibrated_on=datetime.date(2026, 12, 3))
    return Plate.objects.create(calibration=calibration, label="1A")


@pytest.fixture
def seed_files(seed_dir):
    return [services.UploadedFile(name, (seed_dir / name).read_bytes()) for name in ("I-II.csv", "III-IV.csv")]
