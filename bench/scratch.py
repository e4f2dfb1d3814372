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


def plain_http_cookie_jar():
    """A cookie jar for the load tests' plain-HTTP hop to gunicorn.

    The production settings mark the session and CSRF cookies Secure; behind
    the TLS proxy of a real deployment (which ``X-Forwarded-Proto: https``
    stands for) the browser sends them back. This jar does the same over the
    plain-HTTP connection on 127.0.0.1."""
    from requests.cookies import RequestsCookieJar

    class PlainHttpJar(RequestsCookieJar):
        def set_cookie(self, cookie, *args, **kwargs):
            cookie.secure = False
            return super().set_cookie(cookie, *args, **kwargs)

    return PlainHttpJar()
