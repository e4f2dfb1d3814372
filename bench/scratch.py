"""A scratch database for the benchmarks: made anew, migrated, Django set up."""

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def scratch_django(database_url: str) -> None:
    """Point Django at ``database_url`` (an SQLite file is deleted first, PostgreSQL flushed) and migrate."""
    sys.path.insert(0, str(ROOT))
    if database_url.startswith("sqlite:///"):
        path = Path(database_url.removeprefix("sqlite:///"))
        path.parent.mkdir(parents=True, exist_ok=True)
        path.unlink(missing_ok=True)
    os.environ["DATABASE_URL"] = database_url
    os.environ.setdefault("DJANGO_SETTINGS_MODULE", "config.settings.base")
    import django

    django.setup()
    from django.conf import settings
    from django.core.management import call_command

    settings.ALLOWED_HOSTS = ["testserver"]
    call_command("migrate", verbosity=0)
    if database_url.startswith("postgres"):
        call_command("flush", interactive=False, verbosity=0)


def default_url(name: str) -> str:
    return f"sqlite:///{ROOT / 'bench' / 'out' / name}"
