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
def media_root(request, settings, tmp_path):
    """Each test stores its files in a folder of its own (the storage is a folder in tests); in a module of
    one issued certificate (``certificate_world``), the world's folder."""
    shared = _shared(request)
    settings.MEDIA_ROOT = shared["media"] if shared else tmp_path / "media"
    return settings.MEDIA_ROOT


@pytest.fixture(scope="session")
def s3_server():
    """An S3 server over HTTP on 127.0.0.1 for this test process (tests/s3.py)."""
    from tests.s3 import S3Server

    server = S3Server()
    yield server
    server.stop()


@pytest.fixture
def bucket(request, s3_server, settings):
    """The lab's files and backups in a bucket of the test's own (``STORAGE=s3``); ask for it before the
    records, so that they are stored there."""
    if "certificate_world" in request.fixturenames:
        pytest.fail("the module's certificate_world keeps its files in a folder: not with a bucket")
    created = s3_server.new_bucket()
    settings.STORAGES = {**settings.STORAGES, **s3_server.storages(created.name)}
    return created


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


# A module whose tests each need an issued certificate, and do not change the stored files, shares one:
#     pytestmark = pytest.mark.usefixtures("certificate_world")
# Its tests then get the world's people, calibrator configuration, calibration and certificate from the
# fixtures below (read afresh from the database each time); each test runs in a savepoint of the world's
# transaction, so that what it changes in the database is rolled back before the next (#32, 4).

@pytest.fixture(scope="module")
def certificate_world(django_db_setup, django_db_blocker, tmp_path_factory):
    """The people, the seed configuration, a calibration of plate 1A and its issued certificate, built once
    for the module in a transaction rolled back at its end, with stored files of their own."""
    media = tmp_path_factory.mktemp("media")
    with factories.module_world(django_db_blocker, media):
        people = factories.people()
        configuration = factories.lab_configuration()
        calibration = factories.new_calibration(configuration, user=people["tech"])
        certificate = factories.issue(calibration, people)
        yield {"media": media, "people": {role: user.pk for role, user in people.items()},
               "configuration": configuration.pk, "calibration": calibration.pk, "certificate": certificate.pk}


def _shared(request) -> dict | None:
    if "certificate_world" not in request.fixturenames:
        return None
    marker = request.node.get_closest_marker("django_db")
    if "transactional_db" in request.fixturenames or (marker and marker.kwargs.get("transaction")):
        pytest.fail("a transactional test would commit inside the module's shared certificate_world: "
                    "move it to a module of its own")
    return request.getfixturevalue("certificate_world")


@pytest.fixture
def people(request, db):
    shared = _shared(request)
    if shared:
        from django.contrib.auth.models import User

        return {role: User.objects.get(pk=pk) for role, pk in shared["people"].items()}
    return factories.people()


@pytest.fixture
def technician(people):
    return people["tech"]


@pytest.fixture
def lab_setup(request, db, people):
    """A calibrator configuration from the seed plate's calibrator file."""
    shared = _shared(request)
    if shared:
        from equipment.models import CalibratorConfiguration

        return CalibratorConfiguration.objects.get(pk=shared["configuration"])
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
def calibration(request, lab_setup, people):
    """A calibration in progress whose plate 1A is uploaded and reduced (in a module of one certificate,
    the world's calibration, issued)."""
    shared = _shared(request)
    if shared:
        from calibration.models import Calibration

        return Calibration.objects.get(pk=shared["calibration"])
    return factories.new_calibration(lab_setup, user=people["tech"])


@pytest.fixture
def issued(request, calibration, people):
    shared = _shared(request)
    if shared:
        from reports.models import Certificate

        return Certificate.objects.get(pk=shared["certificate"])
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
    """The slowest tests (servers in subprocesses) first, so that a parallel run does not end waiting for them;
    the tests of a module that builds a world of records once (a module-scoped fixture on the database) on
    one worker, which builds it once."""
    for item in items:
        definitions = item._fixtureinfo.name2fixturedefs.values()
        if any(defs[-1].scope == "module" and "django_db_blocker" in defs[-1].argnames for defs in definitions):
            item.add_marker(pytest.mark.xdist_group(f"world of {item.module.__name__}"))
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
