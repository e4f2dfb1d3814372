"""Production settings pass Django's deployment checks; every page sends the security headers."""

import os
import re
import secrets
import subprocess
import sys
from pathlib import Path

import pytest
from django.urls import reverse

ROOT = Path(__file__).resolve().parents[2]


def production_environment(**extra):
    # The browser tests allow async-unsafe ORM calls in this process; a server never does.
    env = {k: v for k, v in os.environ.items() if k not in ("DJANGO_ALLOW_ASYNC_UNSAFE", "DJANGO_SECRET_KEY")}
    return {**env, "DJANGO_SETTINGS_MODULE": "config.settings.production", "DJANGO_ALLOWED_HOSTS": "lab.example.org",
            "SITE_URL": "https://lab.example.org",
            "AUDIT_KEYS": "k1:" + secrets.token_urlsafe(32), **extra}


def test_check_deploy_is_clean_under_the_production_settings(tmp_path):
    # a database of its own: the suite's PostgreSQL role owns its tables, which check --deploy names (audit.W001,
    # tests/audit/test_append_only.py)
    env = production_environment(DJANGO_SECRET_KEY=secrets.token_urlsafe(50),
                                 DATABASE_URL=f"sqlite:///{tmp_path / 'empty.sqlite3'}")
    done = subprocess.run([sys.executable, "manage.py", "check", "--deploy", "--fail-level", "WARNING"],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "System check identified no issues" in done.stdout


def test_production_settings_refuse_to_start_without_a_secret_key():
    env = production_environment()
    done = subprocess.run([sys.executable, "manage.py", "check"], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode != 0
    assert "ImproperlyConfigured: DJANGO_SECRET_KEY must be set" in done.stderr
    env = production_environment(DJANGO_SECRET_KEY=secrets.token_urlsafe(50))
    del env["SITE_URL"]
    done = subprocess.run([sys.executable, "manage.py", "check"], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode != 0 and "SITE_URL must be the address customers reach" in done.stderr


@pytest.mark.parametrize("keys, reason", [
    ("k1:a", "the secret has 1 bytes; at least 32"),
    ("k1:" + "s" * 40 + ",k2", "AUDIT_KEYS entry 2 is not id:secret"),  # a comma that would cut a key
    ("k1:" + "s" * 40 + ",k1:" + "t" * 40, "the id 'k1' is used twice"),
])
def test_production_settings_refuse_a_short_or_malformed_audit_key(keys, reason):
    env = production_environment(DJANGO_SECRET_KEY=secrets.token_urlsafe(50), AUDIT_KEYS=keys)
    done = subprocess.run([sys.executable, "manage.py", "check", "--deploy"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode != 0 and reason in done.stderr, done.stderr


def test_the_system_check_refuses_a_short_audit_key_in_any_environment(settings):
    from audit.apps import audit_keys_check

    settings.AUDIT_KEYS = "dev:short"
    assert [error.id for error in audit_keys_check(None)] == ["audit.E001"]
    settings.AUDIT_KEYS = "dev:" + "x" * 32
    assert audit_keys_check(None) == []


def test_pages_send_the_security_headers(client, technician):
    client.force_login(technician)
    for url in (reverse("login"), reverse("dashboard"), reverse("api-docs")):
        response = client.get(url)
        policy = response["Content-Security-Policy"]
        script_src = re.search(r"script-src ([^;]*)", policy).group(1)
        assert "unsafe-inline" not in script_src and "'self'" in script_src
        assert "frame-ancestors 'none'" in policy
        assert response["X-Content-Type-Options"] == "nosniff"
        assert response["Referrer-Policy"] == "same-origin"
        assert response["X-Frame-Options"] == "DENY"


def test_no_page_has_an_inline_script(client, technician, plate):
    client.force_login(technician)
    for url in (reverse("dashboard"), plate.get_absolute_url(), reverse("api-docs")):
        html = client.get(url).content.decode()
        assert not re.search(r"<script(?![^>]*\bsrc=)[^>]*>", html), url


def test_with_debug_on_only_a_superuser_sees_the_debug_pages(client, settings, people, customer_user):
    """``make run`` runs with DEBUG on: Django's debug 404 lists every URL; nobody but a superuser sees it."""
    from django.contrib.auth.models import User

    settings.DEBUG = True
    unknown = ("/calibrations/999999/", "/portal/", "/verify/CAL-2026-0001/pdf/", "/no/such/page/")
    for who in (None, customer_user, people["tech"]):  # anonymous, a customer, staff (issue #22, 9)
        client.logout()
        if who is not None:
            client.force_login(who)
        for url in unknown if who == people["tech"] else unknown[2:]:
            response = client.get(url)
            html = response.content.decode()
            assert response.status_code == 404 and "URLconf" not in html and "Not found" in html, (who, url)
    response = client.get("/audit/")  # the technician's role may not open it
    assert response.status_code == 403 and "Only an auditor or a lab administrator may do this." in \
        response.content.decode()
    client.force_login(User.objects.create_superuser("root", password="x" * 12))
    assert "URLconf" in client.get("/calibrations/999999/").content.decode()
    assert "URLconf" in client.get("/no/such/page/").content.decode()
