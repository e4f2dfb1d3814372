"""The mixed load of ``bench/load.py``: customers, staff and technicians of one lab.

Run by ``bench/load.py`` (its smoke run runs this file too), which seeds the lab, writes the plan this
file reads (``LOAD_PLAN``: users, plates, certificates) and starts gunicorn. Requests carry
``X-Forwarded-Proto: https``, as behind the TLS proxy of a real deployment, so
that the production settings (secure cookies, CSRF origin checks) hold. Each
technician's upload is a file of its own (its last r differs below 0.1 um), and
its answer is written to the plan's ``uploads_log``, so that load.py can count
every upload afterwards: each answered 302 stored exactly once.
"""

import hashlib
import itertools
import json
import os
import random
import re
import secrets

from locust import HttpUser, between, task
from scratch import plain_http_cookie_jar

PLAN = json.loads(open(os.environ["LOAD_PLAN"]).read())
PROXY = {"X-Forwarded-Proto": "https"}
UPLOADS = itertools.count(1)
UPLOADS_LOG = open(PLAN["uploads_log"], "a", buffering=1)  # one line per answer: {"sha256", "status"}


class LabUser(HttpUser):
    abstract = True
    wait_time = between(0.2, 1.0)  # busy people: a click every 0.6 s on average
    accounts: list[str] = []

    def on_start(self):
        # Cookies are Secure (production settings); the proxy header makes this plain-HTTP hop count as HTTPS.
        self.client.cookies = plain_http_cookie_jar()
        self.client.headers.update({**PROXY, "Origin": self.host.replace("http://", "https://")})
        self.client.headers["Referer"] = self.host.replace("http://", "https://") + "/"
        username = self.accounts[random.randrange(len(self.accounts))]
        login = self.client.get("/accounts/login/", name="login page")
        self.client.post("/accounts/login/", name="login", allow_redirects=False, data={
            "username": username, "password": PLAN["password"], "csrfmiddlewaretoken": _csrf(login.text)})

    def csrf(self) -> str:
        return self.client.cookies.get("csrftoken", "")


class Customer(LabUser):
    """Lists the certificates of their cameras and downloads one."""

    weight = 4

    def on_start(self):
        self.mine = random.choice(PLAN["customers"])  # an account with a certificate of its own
        self.accounts = [self.mine["username"]]
        super().on_start()

    @task(2)
    def portal(self):
        self.client.get("/portal/", name="customer: portal (list)")

    @task(1)
    def camera(self):
        self.client.get(f"/portal/cameras/{self.mine['camera']}/", name="customer: camera page")

    @task(2)
    def download(self):
        with self.client.get(f"/portal/certificates/{self.mine['number']}/pdf/", name="customer: download PDF",
                             catch_response=True) as response:
            if response.ok and not response.content.startswith(b"%PDF"):
                response.failure("not a PDF")


class Staff(LabUser):
    """Opens plate pages (figures, tables) and the calibration list."""

    weight = 4
    accounts = PLAN["staff"]

    @task(3)
    def plate(self):
        self.client.get(f"/plates/{random.choice(PLAN['reduced_plates'])}/", name="staff: plate page")

    @task(1)
    def calibrations(self):
        self.client.get("/calibrations/", name="staff: calibration list")

    @task(1)
    def calibration(self):
        self.client.get(f"/calibrations/{random.choice(PLAN['calibrations'])}/", name="staff: calibration page")


class Technician(LabUser):
    """Uploads both r-tables of a plate in progress (the upload reduces the plate), every few seconds."""

    weight = 1
    wait_time = between(2.0, 6.0)
    accounts = PLAN["technicians"]

    @task
    def upload(self):
        plate = random.choice(PLAN["upload_plates"])
        first = PLAN["rtables"]["I-II.csv"].replace("153.690", f"153.690{next(UPLOADS):05d}", 1).encode()
        files = [("files", ("I-II.csv", first, "text/csv")),
                 ("files", ("III-IV.csv", PLAN["rtables"]["III-IV.csv"].encode(), "text/csv"))]
        with self.client.post(f"/plates/{plate}/rtables/", name="technician: upload r-tables", files=files,
                              data={"fit_min_deg": "20", "cfl_criterion": "balanced", "once": secrets.token_hex(16),
                                    "csrfmiddlewaretoken": self.csrf()},
                              allow_redirects=False, catch_response=True) as response:
            UPLOADS_LOG.write(json.dumps({"sha256": hashlib.sha256(first).hexdigest(),
                                          "status": response.status_code}) + "\n")
            if response.status_code != 302:  # 0: no answer (the connection cut)
                response.failure(f"upload answered {response.status_code}")


def _csrf(page: str) -> str:
    match = re.search(r'name="csrfmiddlewaretoken" value="([^"]+)"', page)
    return match.group(1) if match else ""
