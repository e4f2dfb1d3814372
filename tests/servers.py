"""Servers in subprocesses, as ``make serve`` runs them: the production settings on a site of the test's own."""

import json
import os
import secrets
import socket
import time
import urllib.request
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# Subprocess servers: slow, so on one worker of a parallel run, which prepares their site once.
def server_test(test):
    return pytest.mark.slow(pytest.mark.xdist_group("servers")(test))


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def production_environment(tmp_path) -> dict:
    """What ``make serve`` needs, with a database and a file storage of the test's own."""
    # no timestamp authority of its own: a real laboratory refuses the suite's in-process one (a demo's), so
    # this one chose PAdES-B-B (tests/reports/test_long_term_signatures.py tests the timestamps)
    env = {k: v for k, v in os.environ.items() if k != "DJANGO_ALLOW_ASYNC_UNSAFE" and not k.startswith("TSA_")}
    env["SIGNATURE_LEVEL"] = "B-B"
    env.update({"DJANGO_SETTINGS_MODULE": "config.settings.production", "DJANGO_SECRET_KEY": secrets.token_urlsafe(50),
                "DJANGO_ALLOWED_HOSTS": "127.0.0.1", "DJANGO_SSL_REDIRECT": "0", "SITE_URL": "http://127.0.0.1",
                "AUDIT_KEYS": "k1:" + secrets.token_urlsafe(32), "LAB_ADDRESS": "1 Test Road, Test Town",
                "LAB_COUNTRY": "GB",
                "DATABASE_URL": f"sqlite:///{tmp_path / 'serve.sqlite3'}", "MEDIA_ROOT": str(tmp_path / "media"),
                "DJANGO_STATIC_ROOT": str(tmp_path / "static"),
                # a laboratory's evidence for the one input no record of the demo states (#30, 4)
                "LAB_UNCERTAINTY_EVIDENCE": json.dumps({"u_fiducial_mm": "pointing study FP-1 of 2026-01-05"})})
    return env


def wait_for(url: str):
    """The first answer of a server that is starting."""
    for _ in range(150):
        try:
            return urllib.request.urlopen(url, timeout=5)
        except OSError:
            time.sleep(0.2)
    raise AssertionError(f"no answer from {url}")


