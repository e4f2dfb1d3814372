import os
import shutil
from pathlib import Path

import pytest
from hypothesis import settings as hypothesis_settings

from tests import factories

# A developer's run tries 30 examples per fuzzer; CI 500 (HYPOTHESIS_PROFILE=ci, .ci/run).
hypothesis_settings.register_profile("dev", max_examples=30, deadline=None)
# CI's runs are repeatable: the same examples every run (derandomize), so a failure is seen again
hypothesis_settings.register_profile("ci", max_examples=500, deadline=None, print_blob=True, derandomize=True)
hypothesis_settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "dev"))

grant = factories.grant
SEED = factories.SEED


@pytest.fixture(autouse=True)
def media_root(settings, tmp_path):
    """Each test stores its files in a folder of its own (the storage is a folder in tests)."""
    settings.MEDIA_ROOT = tmp_path / "media"
    return settings.MEDIA_ROOT


@pytest.fixture
def seed_dir() -> Path:
    return SEED


@pytest.fixture
def seed_calibrator():
    from calibration.reduction import read_calibrator

    return read_calibrator(SEED / "calibrator.csv")


@pytest.fixture
def seed_rtables(seed_calibrator):
    from calibration.reduction import read_rtable

    return [read_rtable(SEED / name, seed_calibrator) for name in ("I-II.csv", "III-IV.csv")]


@pytest.fixture
def seed_plates(seed_calibrator):
    """The seed paper's two plates as the adjustment takes them: 1A at 0 degrees, 2B at 180."""
    from calibration.reduction import read_rtable

    return [(orientation, [read_rtable(folder / name, seed_calibrator) for name in ("I-II.csv", "III-IV.csv")])
            for orientation, folder in ((0.0, SEED), (180.0, factories.SEED_2B))]


@pytest.fixture
def seed_files():
    return factories.seed_files()


# --- the lab's people and records (tests/factories.py) ----------------------


@pytest.fixture
def people(db):
    return factories.people()


@pytest.fixture
def technician(people):
    return people["tech"]


@pytest.fixture
def lab_setup(db, people):
    """A calibrator configuration from the seed plate's calibrator file."""
    return factories.lab_configuration()


@pytest.fixture
def configuration(lab_setup):
    return lab_setup


@pytest.fixture
def plate(lab_setup, technician):
    """A plate 1A of a calibration in progress, without r-tables yet."""
    calibration = factories.new_calibration(lab_setup, user=technician, plates=("1A",), upload=False)
    return calibration.plates.get()


@pytest.fixture
def calibration(lab_setup, people):
    """A calibration in progress whose plate 1A is uploaded and reduced."""
    return factories.new_calibration(lab_setup, user=people["tech"])


@pytest.fixture
def issued(calibration, people):
    return factories.issue(calibration, people)


@pytest.fixture
def customer_user(issued):
    from reports.models import CustomerMembership

    user = factories.make_user("client", factories.CUSTOMER)
    CustomerMembership.objects.create(user=user, customer=issued.calibration.camera.customer)
    return user


def lab_row_counts() -> dict[str, int]:
    """Rows of every lab record and the stored files, to check that a refused request saved nothing."""
    from django.apps import apps

    from common import storage

    counts = {model.__name__: model.objects.count()
              for app in ("calibration", "reports", "audit") for model in apps.get_app_config(app).get_models()
              if not model.__name__.startswith("Historical")}
    counts["stored files"] = len(storage.all_names())
    return counts


def pytest_sessionfinish(session, exitstatus):
    """Remove the run's stored files (config/settings/test.py gives each run its own folder)."""
    from django.conf import settings as django_settings

    media = Path(str(getattr(django_settings, "MEDIA_ROOT", "")))
    if media.name.startswith("calibration-test-media-"):
        shutil.rmtree(media, ignore_errors=True)


def pytest_collection_modifyitems(items):
    """The slowest tests (servers in subprocesses) first, so that a parallel run does not end waiting for them."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
