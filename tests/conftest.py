import shutil
from pathlib import Path

import pytest
from hypothesis import settings as hypothesis_settings

# CI runs the fuzzers with more examples than a developer's quick run.
hypothesis_settings.register_profile("default", max_examples=300, deadline=None)
hypothesis_settings.load_profile("default")

SEED = Path(__file__).resolve().parent.parent / "calibration" / "demo" / "seed-plate-1A"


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


def grant(user, *roles):
    """Give a user more roles (one person may hold several)."""
    from django.contrib.auth.models import Group

    for role in roles:
        user.groups.add(Group.objects.get_or_create(name=role)[0])
    if hasattr(user, "_lab_roles"):
        del user._lab_roles
    return user


def lab_row_counts() -> dict[str, int]:
    """Rows of every lab record and the stored files, to check that a refused request saved nothing."""
    from django.apps import apps

    from calibration import storage

    counts = {model.__name__: model.objects.count()
              for app in ("calibration", "reports") for model in apps.get_app_config(app).get_models()
              if not model.__name__.startswith("Historical")}
    counts["stored files"] = len(storage.all_names())
    return counts


def pytest_sessionfinish(session, exitstatus):
    """Remove the run's stored files (config/settings/test.py gives each run its own folder)."""
    from django.conf import settings as django_settings

    media = Path(str(getattr(django_settings, "MEDIA_ROOT", "")))
    if media.name.startswith("calibration-test-media-"):
        shutil.rmtree(media, ignore_errors=True)
