"""Two application servers on one database and one file storage: any request may reach either.

Two gunicorn masters with the production settings share a database and a
MEDIA_ROOT, as behind a load balancer. A session opened on one serves on the
other, an upload through one is seen (with its figures) through the other,
and a PDF issued earlier is downloaded through either.
"""

import hashlib
import re
import sqlite3
import subprocess
import sys
import urllib.error
import urllib.request
import uuid
from http.cookies import SimpleCookie
from pathlib import Path

from tests.servers import ROOT, free_port, server_test, wait_for

SEED = ROOT / "calibration" / "demo" / "seed-plate-1A"


class Browser:
    """Just enough of a browser behind a TLS proxy: cookies kept per user, sent to whichever server."""

    def __init__(self):
        self.cookies = {}

    def request(self, url, data=None, headers=None):
        origin = url.split("/", 3)[:3]
        request = urllib.request.Request(url, data=data, headers={
            "X-Forwarded-Proto": "https", "Origin": "https://" + origin[2], "Referer": "https://" + origin[2] + "/",
            "Cookie": "; ".join(f"{k}={v}" for k, v in self.cookies.items()), **(headers or {})})
        opener = urllib.request.build_opener(NoRedirect)
        try:
            response = opener.open(request, timeout=30)
        except urllib.error.HTTPError as error:
            response = error
        for header in response.headers.get_all("Set-Cookie") or []:
            for name, morsel in SimpleCookie(header).items():
                self.cookies[name] = morsel.value
        return response.status, response.read(), response.headers

    def log_in(self, server, username):
        status, page, _ = self.request(f"{server}/accounts/login/")
        token = re.search(rb'name="csrfmiddlewaretoken" value="([^"]+)"', page).group(1).decode()
        body = f"username={username}&password=calibrate&csrfmiddlewaretoken={token}".encode()
        status, _, _ = self.request(f"{server}/accounts/login/", body,
                                    {"Content-Type": "application/x-www-form-urlencoded"})
        assert status == 302, status


class NoRedirect(urllib.request.HTTPRedirectHandler):
    def redirect_request(self, *args, **kwargs):
        return None


def multipart(fields: dict, files: list[tuple[str, bytes]]) -> tuple[bytes, str]:
    boundary = uuid.uuid4().hex
    parts = [f'--{boundary}\r\nContent-Disposition: form-data; name="{k}"\r\n\r\n{v}\r\n'.encode()
             for k, v in fields.items()]
    parts += [f'--{boundary}\r\nContent-Disposition: form-data; name="files"; filename="{name}"\r\n'
              f"Content-Type: text/csv\r\n\r\n".encode() + content + b"\r\n" for name, content in files]
    return b"".join(parts) + f"--{boundary}--\r\n".encode(), f"multipart/form-data; boundary={boundary}"


@server_test
def test_two_servers_share_sessions_files_and_figures(served_copy, tmp_path):
    env = served_copy
    servers, processes = [], []
    try:
        for _ in range(2):
            port = free_port()
            processes.append(subprocess.Popen(
                [str(Path(sys.executable).parent / "gunicorn"), "config.wsgi:application",
                 "--bind", f"127.0.0.1:{port}", "--workers", "1"], cwd=ROOT, env=env,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
            servers.append(f"http://127.0.0.1:{port}")
        for server in servers:
            wait_for(f"{server}/healthz")
        a, b = servers

        tech = Browser()
        tech.log_in(a, "tech")
        status, page, _ = tech.request(f"{b}/calibrations/?status=in_progress")
        assert status == 200 and b"Log in" not in page  # the session opened on A serves on B
        with sqlite3.connect(tmp_path / "serve.sqlite3") as db:  # the demo's plate in progress
            (plate,), = db.execute("SELECT p.id FROM calibration_plate p JOIN calibration_calibration c "
                                   "ON p.calibration_id = c.id WHERE c.status = 'in_progress' "
                                   "AND p.label = '1A'").fetchall()
        remeasured = (SEED / "I-II.csv").read_bytes().replace(b"152.368", b"152.371")
        body, content_type = multipart(
            {"fit_min_deg": "20", "cfl_criterion": "balanced", "csrfmiddlewaretoken": tech.cookies["csrftoken"],
             "once": uuid.uuid4().hex},  # the page's one-time token (common/once.py)
            [("I-II-remeasured.csv", remeasured)])
        status, _, _ = tech.request(f"{a}/plates/{plate}/rtables/", body, {"Content-Type": content_type})
        assert status == 302
        status, page, _ = tech.request(f"{b}/plates/{plate}/")
        assert status == 200
        assert b"I-II-remeasured.csv" in page and hashlib.sha256(remeasured).hexdigest()[:12].encode() in page
        assert page.count(b"<svg") >= 3  # the figures, drawn on A's upload or here

        customer = Browser()
        customer.log_in(b, "customer")
        status, portal, _ = customer.request(f"{a}/portal/")
        camera = re.search(rb'href="(/portal/cameras/\d+/)"', portal).group(1).decode()
        status, page, _ = customer.request(f"{b}{camera}")
        number = re.search(rb"CAL-\d{4}-\d{4}", page).group(0).decode()
        downloads = [customer.request(f"{server}/portal/certificates/{number}/pdf/") for server in servers]
        for status, pdf, headers in downloads:
            assert status == 200 and pdf.startswith(b"%PDF")
            assert hashlib.sha256(pdf).hexdigest() == headers["X-Content-SHA256"]
        assert downloads[0][1] == downloads[1][1]
    finally:
        for process in processes:
            process.terminate()
            process.wait(timeout=30)
