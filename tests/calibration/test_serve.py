"""The production configuration served by gunicorn, as ``make serve`` runs it."""

import json
import os
import secrets
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def production_environment(tmp_path) -> dict:
    """What ``make serve`` needs, with a database and a file storage of the test's own."""
    env = {k: v for k, v in os.environ.items() if k != "DJANGO_ALLOW_ASYNC_UNSAFE"}
    env.update({"DJANGO_SETTINGS_MODULE": "config.settings.production", "DJANGO_SECRET_KEY": secrets.token_urlsafe(50),
                "DJANGO_ALLOWED_HOSTS": "127.0.0.1", "DJANGO_SSL_REDIRECT": "0",
                "AUDIT_KEYS": "k1:" + secrets.token_urlsafe(32),
                "DATABASE_URL": f"sqlite:///{tmp_path / 'serve.sqlite3'}", "MEDIA_ROOT": str(tmp_path / "media"),
                "DJANGO_STATIC_ROOT": str(tmp_path / "static")})
    return env


def wait_for(url: str):
    """The first answer of a server that is starting."""
    for _ in range(150):
        try:
            return urllib.request.urlopen(url, timeout=5)
        except OSError:
            time.sleep(0.2)
    raise AssertionError(f"no answer from {url}")


def test_gunicorn_serves_pages_and_static_files_with_the_production_settings(tmp_path):
    env = production_environment(tmp_path)
    manage = [sys.executable, "manage.py"]
    subprocess.run([*manage, "migrate", "-v", "0"], cwd=ROOT, env=env, check=True, timeout=300)
    subprocess.run([*manage, "collectstatic", "--no-input", "-v", "0"], cwd=ROOT, env=env, check=True, timeout=300)
    port = free_port()
    server = subprocess.Popen(
        [str(Path(sys.executable).parent / "gunicorn"), "config.wsgi:application", "--bind", f"127.0.0.1:{port}",
         "--workers", "2"], cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        page = wait_for(f"http://127.0.0.1:{port}/accounts/login/")
        html = page.read().decode()
        assert page.status == 200 and "Log in" in html
        assert "Content-Security-Policy" in page.headers and "Strict-Transport-Security" not in page.headers
        stylesheet = html.split('rel="stylesheet" href="', 1)[1].split('"', 1)[0]
        assert stylesheet.startswith("/static/css/app.") and stylesheet != "/static/css/app.css"  # hashed name
        css = urllib.request.urlopen(f"http://127.0.0.1:{port}{stylesheet}", timeout=5)
        assert css.status == 200 and "max-age" in css.headers["Cache-Control"]
        health = urllib.request.urlopen(f"http://127.0.0.1:{port}/healthz", timeout=5)
        assert health.status == 200
        assert json.loads(health.read()) == {"status": "ok", "database": "ok", "storage": "ok"}
    finally:
        server.terminate()
        output = server.communicate(timeout=30)[0].decode()
    records = [json.loads(line) for line in output.splitlines() if line.startswith("{")]
    assert records, "the server logs JSON lines"
    assert [r for r in records if r.get("logger") == "django.request" and r.get("level") == "ERROR"] == []
