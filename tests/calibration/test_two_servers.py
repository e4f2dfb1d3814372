"""Two application servers on one database and one file storage: any request may reach either.

Two gunicorn masters with the production settings share a database and a
MEDIA_ROOT, as behind a load balancer. A session opened on one serves on the
other, an upload through one is seen (with its figures) through the other,
and a PDF issued earlier is downloaded through either. And the same with the
files in a bucket of an S3 server over HTTP (``STORAGE=s3``, tests/s3.py): a
certificate issued on one is downloaded and verified on the other, and
neither keeps a file on its disk.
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

import pytest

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


def start_two(env, processes, **output) -> list[str]:
    servers = []
    for _ in range(2):
        port = free_port()
        processes.append(subprocess.Popen(
            [str(Path(sys.executable).parent / "gunicorn"), "config.wsgi:application",
             "--bind", f"127.0.0.1:{port}", "--workers", "1"], cwd=ROOT, env=env,
            **({"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL} | output)))
        servers.append(f"http://127.0.0.1:{port}")
    for server in servers:
        wait_for(f"{server}/healthz")
    return servers


@server_test
@pytest.mark.parametrize("files", ["folder", "bucket"])
def test_two_servers_share_sessions_files_and_figures(files, request, tmp_path):
    env = request.getfixturevalue("served_copy") if files == "folder" else \
        request.getfixturevalue("served_from_bucket")[0]
    processes = []
    try:
        a, b = start_two(env, processes)
        servers = [a, b]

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


# The demo's calibration in progress taken to "accepted" as its technician and reviewer would (the reviewer's
# decision on its failed model check included, as tests/factories.py does): what stays is the signatory's.
ACCEPT = """
import django; django.setup()
from django.contrib.auth.models import User
from calibration.models import Calibration
from reports import services
from reports.certification import certified_figures
from tests.factories import SEED_DECISION

users = {user.username: user for user in User.objects.all()}
calibration = Calibration.objects.get(status="in_progress")
if certified_figures(calibration)["model_check"]["failed"]:
    services.model_check_decide(calibration=calibration, user=users["reviewer"], cause=SEED_DECISION,
                                decision="issue_scaled")
services.calibration_submit(calibration=calibration, user=users["tech"])
services.calibration_review(calibration=calibration, user=users["reviewer"], accept=True)
print(f"accepted calibration {calibration.pk}")
"""


@server_test
def test_two_servers_on_one_bucket_a_certificate_issued_on_one_is_downloaded_and_verified_on_the_other(
        served_from_bucket, tmp_path):
    env, bucket = served_from_bucket
    done = subprocess.run([sys.executable, "-c", ACCEPT], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    calibration = int(re.search(r"^accepted calibration (\d+)$", done.stdout, re.M).group(1))
    before = set(bucket.keys("files/certificates/"))
    processes = []
    try:
        a, b = start_two(env, processes)
        signatory = Browser()
        signatory.log_in(a, "signatory")
        status, page, _ = signatory.request(f"{a}/calibrations/{calibration}/")
        assert status == 200 and b"Issue certificate" in page
        body = (f"password=calibrate&once={uuid.uuid4().hex}"
                f"&csrfmiddlewaretoken={signatory.cookies['csrftoken']}").encode()
        status, _, _ = signatory.request(f"{a}/calibrations/{calibration}/issue/", body,
                                         {"Content-Type": "application/x-www-form-urlencoded"})
        assert status == 302, status
        with sqlite3.connect(tmp_path / "serve.sqlite3") as db:
            number, revision, stored_as, sha256, dcc_stored_as, dcc_sha256 = db.execute(
                "SELECT number, revision, stored_as, sha256, dcc_stored_as, dcc_sha256 FROM reports_certificate "
                "WHERE calibration_id = ?", (calibration,)).fetchone()
        # the PDF and the DCC are in the bucket, as issued on A
        assert set(bucket.keys("files/certificates/")) - before == {f"files/{stored_as}", f"files/{dcc_stored_as}"}
        assert hashlib.sha256(bucket.file(stored_as)).hexdigest() == sha256
        assert hashlib.sha256(bucket.file(dcc_stored_as)).hexdigest() == dcc_sha256

        # B, which never saw the issue, answers both files from the bucket
        status, pdf, headers = signatory.request(f"{b}/certificates/{number}/pdf/")
        assert status == 200 and pdf == bucket.file(stored_as) and headers["X-Content-SHA256"] == sha256
        status, dcc, _ = signatory.request(f"{b}/api/v1/certificates/{number}/dcc")
        assert status == 200 and dcc == bucket.file(dcc_stored_as)
        # and B's verify page, anonymous, finds each file a revision issued here, its signature intact
        visitor = Browser()
        for content, name in ((pdf, "certificate.pdf"), (dcc, "certificate.dcc.xml")):
            status, page, _ = visitor.request(f"{b}/verify/{number}/")
            token = re.search(rb'name="csrfmiddlewaretoken" value="([^"]+)"', page).group(1).decode()
            form, content_type = upload_form({"csrfmiddlewaretoken": token}, "pdf", name, content)
            status, verdict, _ = visitor.request(f"{b}/verify/{number}/", form, {"Content-Type": content_type})
            assert status == 200
            assert b"<strong>Genuine.</strong>" in verdict, name
            assert f"byte-identical to revision {revision} of {number}".encode() in verdict, name
    finally:
        for process in processes:
            process.terminate()
            process.wait(timeout=30)
    assert not (tmp_path / "unused").exists()  # neither server kept a file on its disk


def upload_form(fields: dict, field: str, name: str, content: bytes) -> tuple[bytes, str]:
    boundary = uuid.uuid4().hex
    parts = [f'--{boundary}\r\nContent-Disposition: form-data; name="{k}"\r\n\r\n{v}\r\n'.encode()
             for k, v in fields.items()]
    parts.append(f'--{boundary}\r\nContent-Disposition: form-data; name="{field}"; filename="{name}"\r\n'
                 f"Content-Type: application/octet-stream\r\n\r\n".encode() + content + b"\r\n")
    return b"".join(parts) + f"--{boundary}--\r\n".encode(), f"multipart/form-data; boundary={boundary}"
