"""Load, concurrency and fault tests of the production configuration on PostgreSQL.

    make bench-load / make bench-faults     (install requirements-bench.txt, then run this)
    .venv/bin/python bench/load.py [--plates 100000] [--duration 60] [--users 50] [--faults]
    .venv/bin/python bench/load.py --smoke  # the fault run at smoke size: 1,000 plates, 8 users, 20 s

1. Starts a PostgreSQL server of its own (a new cluster on 127.0.0.1:18543,
   removed at the end, its log in bench/out/load-postgres.log), so that
   restarting it touches nobody's server; or, with ``--database-url``, uses
   that database (flushed first; with ``--faults`` its server, the machine's,
   is restarted with pg_ctlcluster).
   Seeds it with the production settings: the demo's laboratory
   (``load_demo``: a configuration, equipment and people as the test suite's
   production site has them), ``seed_lab`` (10,000 cameras, 100,000 plates),
   and through the services: staff, technician, signatory and customer
   accounts (``scratch.staff``: authorised as the command line grants), 200
   reduced plates, 20 issued certificates, calibrations accepted for the bursts.
2. Serves it with gunicorn (4 workers, ``config.settings.production``) on
   127.0.0.1:18565, files in ``bench/out/load-media``.
3. Runs ``bench/locustfile.py`` headless for ``--duration`` seconds with
   ``--users`` users (customers : staff : technicians = 4 : 4 : 1); each
   technician's upload is a file of its own and its answer is written down.
4. The burst, at a third of the run: 20 clients upload r-tables to the same
   plate (15 valid, 5 refused) and 5 signatories issue certificates, all at
   once. With ``--faults``, three bursts: at a quarter (no fault), at a half
   with a busy gunicorn worker killed (SIGKILL) while it is in flight, at three
   quarters with PostgreSQL restarted (fast: connections cut) while it is in
   flight; a probe asks ``/healthz`` every 0.1 s and times each outage; after
   the load, each calibration whose issue got no answer is issued again.
5. Afterwards counts what was stored: every upload answered 302 (the
   technicians' and the bursts') stored exactly once with its event and its
   file, an upload without an answer stored whole or not at all, nothing of a
   refused one; every calibration of the bursts issued once, certificate
   numbers without duplicates or gaps; every r-table with its measurements and
   every reduction with its r-tables; ``verify_audit`` and ``verify_storage``.
   Exits 1 on any problem: besides those, a 500 in the access log, or a failed
   request other than a 503 or a cut connection (outside ``--faults``: any).

Bounded: only 127.0.0.1, one run of ``--duration`` seconds, ``--users`` users.
Run by hand (or at smoke size by ``make bench-smoke``), never by the test suite.
"""

import argparse
import csv
import hashlib
import json
import logging
import os
import re
import secrets
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import requests
from scratch import (
    OUT,
    ROOT,
    Postgres,
    demo_calibration,
    demo_signer,
    parse,
    plain_http_cookie_jar,
    scratch_django,
    staff,
)

MEDIA = OUT / "load-media"
PLAN_FILE = OUT / "load-plan.json"
UPLOADS_LOG = OUT / "load-uploads.jsonl"
PROXY = {"X-Forwarded-Proto": "https"}
PASSWORD = "load-test-password-2026"
SEED = ROOT / "calibration" / "demo" / "seed-plate-1A"
LOAD_AUDIT_KEYS = "load:" + "y" * 40  # a scratch laboratory's audit key


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--database-url", help="a PostgreSQL database on 127.0.0.1 (default: a server of its own)")
    parser.add_argument("--pg-port", type=int, default=18543, help="the port of the server of its own")
    parser.add_argument("--port", type=int, default=18565, help="gunicorn's port on 127.0.0.1")
    parser.add_argument("--cameras", type=int, default=10_000)
    parser.add_argument("--plates", type=int, default=100_000)
    parser.add_argument("--reduced", type=int, default=200, help="plates reduced for the staff's plate pages")
    parser.add_argument("--customers", type=int, default=20, help="customers, each with an issued certificate")
    parser.add_argument("--duration", type=int, default=60)
    parser.add_argument("--users", type=int, default=50)
    parser.add_argument("--workers", type=int, default=4)
    parser.add_argument("--burst-uploads", type=int, default=20, help="uploads of a burst (a quarter refused)")
    parser.add_argument("--burst-issues", type=int, default=5, help="issues of a burst (one signatory each)")
    parser.add_argument("--faults", action="store_true", help="kill a worker and restart PostgreSQL during the load")
    options = parse(parser, cameras=100, plates=1000, reduced=10, customers=2, duration=20, users=8,
                    burst_uploads=4, burst_issues=1, faults=True)
    if options.database_url and not re.match(r"postgres(ql)?://[^/]*@(127\.0\.0\.1|localhost)[:/]",
                                             options.database_url):
        sys.exit("load.py runs against 127.0.0.1 only")
    options.host = f"http://127.0.0.1:{options.port}"
    options.rounds = 3 if options.faults else 1

    OUT.mkdir(parents=True, exist_ok=True)
    shutil.rmtree(MEDIA, ignore_errors=True)
    for name in ("load-uploads.jsonl", "load-access.log", "load-error.log", "load-app.log"):
        (OUT / name).unlink(missing_ok=True)
    postgres = None
    if options.database_url is None:
        postgres = Postgres(options.pg_port, "bench_load", log=OUT / "load-postgres.log").start()
        options.database_url = postgres.url
    else:  # the machine's server: its role and this database made when missing
        subprocess.run(["bash", str(ROOT / "scripts" / "postgres-setup.sh")], check=True, stdout=subprocess.DEVNULL,
                       env={**os.environ, "PG_DATABASE": options.database_url.rsplit("/", 1)[1]})
    options.postgres = postgres
    try:
        started = time.monotonic()
        demo_signer()
        os.environ.update(server_environment(options))  # the lab is made with the server's settings
        static = collectstatic()  # meanwhile, the lab
        plan = prepare(options)
        if static.wait():
            sys.exit(f"collectstatic failed: see {OUT / 'load-collectstatic.log'}")
        PLAN_FILE.write_text(json.dumps(plan))
        print(f"lab ready in {time.monotonic() - started:.0f} s")

        from django.db import connection

        connection.close()
        server = serve(options)
        try:
            outcome = run(options, plan, server)
        finally:
            server.send_signal(signal.SIGTERM)
            server.wait(timeout=30)
        connection.close()
        checked = time.monotonic()
        problems = report(options, plan, outcome)
        print(f"(set-up {outcome['started'] - started:.0f} s, load {outcome['measured_s']:.0f} s, "
              f"checks {time.monotonic() - checked:.0f} s)")
    finally:
        if postgres is not None:
            postgres.stop()
    sys.exit(1 if problems else 0)


# --- 1. the lab ---------------------------------------------------------------


def server_environment(options) -> dict:
    """The production settings of ``make serve``, as the test suite's production site has them (tests/servers.py),
    on the bench's database, storage and audit key."""
    sys.path.insert(0, str(ROOT))
    from tests.servers import production_environment

    return {**production_environment(OUT / "load-site"), "DJANGO_SECRET_KEY": "load-test-only-" + "x" * 40,
            "AUDIT_KEYS": LOAD_AUDIT_KEYS, "LAB_ADDRESS": "1 Load Road, Bench Town",
            "DATABASE_URL": options.database_url, "MEDIA_ROOT": str(MEDIA),
            "DJANGO_STATIC_ROOT": str(OUT / "load-static")}


def collectstatic() -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "manage.py", "collectstatic", "--no-input", "-v", "0"], cwd=ROOT,
                            stdout=open(OUT / "load-collectstatic.log", "w"), stderr=subprocess.STDOUT)


def prepare(options) -> dict:
    started = time.perf_counter()
    logging.disable(logging.WARNING)  # the production settings log every step of every PDF
    scratch_django(options.database_url)
    from django.conf import settings
    from django.core.management import call_command

    from accounts.roles import REVIEWER, SIGNATORY, TECHNICIAN
    from calibration import plots
    from calibration import services as lab
    from calibration.models import Calibration, Camera, Customer, Plate
    from equipment.models import Calibrator
    from reports import services
    from tests import factories

    settings.DRAFTS_AHEAD = False  # nobody previews here: no background typesetting while the lab is made
    call_command("load_demo", stdout=open(os.devnull, "w"))
    bulk = (Customer, Camera, Calibration, Plate, Calibrator)  # what seed_lab writes in bulk, not through the services
    before = {model: model.objects.order_by("-pk").values_list("pk", flat=True).first() or 0 for model in bulk}
    call_command("seed_lab", cameras=options.cameras, plates=options.plates, stdout=open(os.devnull, "w"))
    seeded = {str(model._meta.verbose_name): [before[model] + 1, model.objects.order_by("-pk").values_list(
        "pk", flat=True).first()] for model in bulk}
    print(f"seeded {Plate.objects.count():,} plates, {Camera.objects.count():,} cameras "
          f"in {time.perf_counter() - started:.0f} s")

    def accounts(name, role, count, **names):
        return [staff(f"{name}{i}", role, password=PASSWORD, first_name=name.capitalize(), last_name=f"Load {i}",
                      **names) for i in range(1, count + 1)]

    reviewers = accounts("staff", REVIEWER, 5)
    technicians = accounts("tech", TECHNICIAN, 5)
    signatories = accounts("sign", SIGNATORY, options.burst_issues, title="Signatory (load test)")
    people = {"tech": technicians[0], "reviewer": reviewers[0]}
    seed_files = factories.seed_files()

    seeded_plates = list(Plate.objects.filter(calibration__status=Calibration.Status.IN_PROGRESS,
                                              rtables__isnull=True).order_by("pk")[:options.reduced + 200])
    reduced, upload_plates = seeded_plates[:options.reduced], [p.pk for p in seeded_plates[options.reduced:]]
    for plate in reduced:  # as a technician's upload does, figures drawn by the page that follows it
        reduction = lab.rtables_upload(plate=plate, files=seed_files, user=technicians[0])
        plots.plate_figures(reduction.result)

    template = Calibration.objects.filter(status=Calibration.Status.IN_PROGRESS, camera__serial="DEMO-001").get()

    def accepted(serial, customer=None):  # the demo's draft again, of a camera of its own: decided, accepted
        return factories.accepted(demo_calibration(template, serial, technicians[0], customer), people)

    customers = []
    of_seed_lab = Customer.objects.filter(name__startswith="Seeded customer").order_by("pk")
    for i, customer in enumerate(of_seed_lab[:options.customers], start=1):
        calibration = accepted(f"LOAD-C{i:03d}", customer)
        certificate = services.certificate_issue(calibration=calibration, user=signatories[0], password=PASSWORD)
        user = services.customer_invite(customer=calibration.camera.customer, username=f"customer{i:02d}",
                                        password=PASSWORD)
        customers.append({"username": user.username, "camera": calibration.camera_id, "number": certificate.number})
    to_sign = [accepted(f"LOAD-S{i:03d}").pk for i in range(1, options.rounds * options.burst_issues + 1)]
    burst_plate = lab.plate_create(calibration=lab.calibration_create(
        fields={"camera": template.camera, "configuration": template.configuration}, technician=technicians[0],
        user=technicians[0]), label="burst", user=technicians[0])
    return {
        "password": PASSWORD,
        "staff": [u.username for u in reviewers],
        "technicians": [u.username for u in technicians],
        "signatories": [u.username for u in signatories],
        "customers": customers,
        "reduced_plates": [p.pk for p in reduced],
        "calibrations": list(Calibration.objects.order_by("-pk").values_list("pk", flat=True)[:200]),
        "upload_plates": upload_plates,
        "rtables": {f.name: f.content.decode() for f in seed_files},
        "uploads_log": str(UPLOADS_LOG),
        "to_sign": to_sign,
        "burst_plate": burst_plate.pk,
        "seeded": seeded,
    }


# --- 2. the server ------------------------------------------------------------


def serve(options) -> subprocess.Popen:
    server = subprocess.Popen(
        [str(Path(sys.executable).parent / "gunicorn"), "config.wsgi:application",
         "--bind", f"127.0.0.1:{options.port}", "--workers", str(options.workers), "--timeout", "60",
         "--access-logfile", str(OUT / "load-access.log"), "--error-logfile", str(OUT / "load-error.log")],
        cwd=ROOT, stdout=open(OUT / "load-app.log", "w"), stderr=subprocess.STDOUT)
    for _ in range(150):
        try:
            if requests.get(f"{options.host}/healthz", timeout=1).ok:
                return server
        except requests.RequestException:
            pass
        time.sleep(0.2)
    server.kill()
    sys.exit(f"gunicorn did not answer on {options.host}; see {OUT / 'load-error.log'}")


def workers(server) -> list[int]:
    done = subprocess.run(["pgrep", "-P", str(server.pid)], capture_output=True, text=True)
    return [int(pid) for pid in done.stdout.split()]


def busy_worker(server) -> tuple[int, bool]:
    """A worker caught running (serving a request, most likely), within 2 s; else the first one."""
    deadline = time.monotonic() + 2
    while time.monotonic() < deadline:
        for pid in workers(server):
            try:
                state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
            except OSError:
                continue
            if state == "R":
                return pid, True
        time.sleep(0.005)
    return workers(server)[0], False


# --- 3-4. the load, the bursts, the faults --------------------------------------


def session(options, username: str) -> requests.Session:
    client = requests.Session()
    client.headers.update({**PROXY, "Origin": options.host.replace("http:", "https:"),
                           "Referer": options.host.replace("http:", "https:") + "/"})
    client.cookies = plain_http_cookie_jar()
    page = client.get(f"{options.host}/accounts/login/", timeout=30)
    token = page.text.split('name="csrfmiddlewaretoken" value="', 1)[1].split('"', 1)[0]
    answer = client.post(f"{options.host}/accounts/login/", allow_redirects=False, timeout=30,
                         data={"username": username, "password": PASSWORD, "csrfmiddlewaretoken": token})
    assert answer.status_code == 302, (username, answer.status_code)
    return client


def refused(options, k: int) -> bool:
    return k % options.burst_uploads >= options.burst_uploads - options.burst_uploads // 4


def burst_files(options, k: int) -> list[tuple[str, bytes]]:
    """Upload k's two r-tables: valid ones differ in their last r by k + 1 um; refused ones have a bad number."""
    first = (SEED / "I-II.csv").read_bytes()
    if refused(options, k):
        first = first.replace(b"117.234", f"117.2x{k}".encode())
    else:
        first = first.replace(b"153.690", f"{153.690 + (k + 1) / 1000:.3f}".encode())
    return [("I-II.csv", first), ("III-IV.csv", (SEED / "III-IV.csv").read_bytes())]


def issue(options, client, calibration: int) -> int | None:
    try:
        return client.post(f"{options.host}/calibrations/{calibration}/issue/", allow_redirects=False, timeout=60,
                           data={"password": PASSWORD, "once": secrets.token_hex(16),
                                 "csrfmiddlewaretoken": client.cookies.get("csrftoken")}).status_code
    except requests.RequestException:
        return None  # no answer: the connection was cut


class Burst(threading.Thread):
    """Round ``number``'s uploads to one plate and issues, released together by a barrier; None: no answer."""

    def __init__(self, options, plan, number: int):
        super().__init__()
        self.options, self.plan, self.number = options, plan, number
        n, m = options.burst_uploads, options.burst_issues
        self.uploads_k = range(number * n, (number + 1) * n)
        self.to_sign = plan["to_sign"][number * m:(number + 1) * m]
        technicians = plan["technicians"]
        self.uploaders = [session(options, technicians[k % len(technicians)]) for k in self.uploads_k]
        self.signers = [session(options, name) for name in plan["signatories"]]
        self.uploads, self.issues, self.seconds = {}, {}, 0.0
        self.answered = threading.Event()  # the first answer: the others are in flight (uploads wait on the plate)

    def run(self):
        barrier = threading.Barrier(len(self.uploaders) + len(self.to_sign))

        def upload(k, client):
            files = [("files", (name, content, "text/csv")) for name, content in burst_files(self.options, k)]
            barrier.wait()
            try:
                self.uploads[k] = client.post(
                    f"{self.options.host}/plates/{self.plan['burst_plate']}/rtables/", files=files,
                    allow_redirects=False, timeout=60, data={
                        "fit_min_deg": "20", "cfl_criterion": "balanced", "once": secrets.token_hex(16),
                        "csrfmiddlewaretoken": client.cookies.get("csrftoken")}).status_code
            except requests.RequestException:
                self.uploads[k] = None
            self.answered.set()

        def sign(client, calibration):
            barrier.wait()
            self.issues[calibration] = issue(self.options, client, calibration)
            self.answered.set()

        threads = [threading.Thread(target=upload, args=pair) for pair in zip(self.uploads_k, self.uploaders)]
        threads += [threading.Thread(target=sign, args=pair) for pair in zip(self.signers, self.to_sign)]
        started = time.perf_counter()
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        self.seconds = time.perf_counter() - started


class Probe(threading.Thread):
    """Asks /healthz every 0.1 s; keeps (time of the answer, what it was: "ok", "503", "cut" for no answer,
    "slow" for none within 2 s)."""

    def __init__(self, host):
        super().__init__(daemon=True)
        self.host, self.samples, self.running = host, [], True

    def run(self):
        while self.running:
            t = time.monotonic()
            try:
                status = requests.get(f"{self.host}/healthz", timeout=2).status_code
                found = "ok" if status == 200 else str(status)
            except requests.Timeout:
                found = "slow"
            except requests.RequestException:
                found = "cut"
            self.samples.append((time.monotonic(), found))
            time.sleep(max(0.0, 0.1 - (time.monotonic() - t)))

    def outages(self, since: float, until: float) -> list[tuple[float, float]]:
        """The runs of probes answered otherwise than 200 or not at all (a queue longer than 2 s apart) between
        ``since`` and ``until``: (start in s after ``since``, seconds)."""
        found, run = [], []
        for t, what in [*self.samples, (float("inf"), "ok")]:
            if since <= t < until and what not in ("ok", "slow"):
                run.append(t)
            elif run and what != "slow":
                found.append((run[0] - since, run[-1] - run[0] + 0.1))
                run = []
        return found

    def slow(self, since: float, until: float) -> float:
        """Seconds of probes between ``since`` and ``until`` that waited more than 2 s (a busy server)."""
        return sum(2.0 for t, what in self.samples if since <= t < until and what == "slow")


def run(options, plan, server) -> dict:
    prefix = OUT / ("load-faults" if options.faults else "load")
    spawn = max(5, options.users // 4)
    ramp = options.users / spawn + options.users * 0.15 + 3  # logins (Argon2) of every user; then stats anew
    bursts = [Burst(options, plan, number) for number in range(options.rounds)]  # their logins before the load
    locust = subprocess.Popen(  # stopped (SIGTERM: stats written) once the run's events are over
        [str(Path(sys.executable).parent / "locust"), "-f", str(ROOT / "bench" / "locustfile.py"), "--headless",
         "-u", str(options.users), "-r", str(spawn), "-t", f"{int(ramp + options.duration + 600)}s",
         "--reset-stats", "--host", options.host, "--csv", str(prefix), "--only-summary", "--loglevel", "WARNING"],
        cwd=ROOT, env={**os.environ, "LOAD_PLAN": str(PLAN_FILE)}, stdout=open(f"{prefix}-locust.log", "w"),
        stderr=subprocess.STDOUT)
    outcome = {"prefix": str(prefix), "bursts": bursts}
    outcome["started"] = time.monotonic()
    time.sleep(ramp)
    start = time.monotonic()
    probe = Probe(options.host)
    probe.start()

    def at(fraction, after=0.0):  # a fraction of the run, and never before ``after`` (a burst may overrun)
        time.sleep(max(0.0, start + fraction * options.duration - time.monotonic(), after - time.monotonic()))

    def burst(number):
        bursts[number].start()
        bursts[number].join()
        return time.monotonic()

    if not options.faults:
        at(1 / 3)
        burst(0)
        at(1)
    else:
        at(1 / 4)
        done = burst(0)  # no fault: every answer as it should be
        at(2 / 4, after=done + 1)
        bursts[1].start()
        bursts[1].answered.wait(timeout=60)  # the rest of the burst in flight
        victim, busy = busy_worker(server)
        killed_at = time.monotonic()
        os.kill(victim, signal.SIGKILL)
        respawned = None
        while time.monotonic() - killed_at < 20:
            pids = workers(server)
            if len(pids) == options.workers and victim not in pids:
                respawned = time.monotonic() - killed_at
                break
            time.sleep(0.05)
        bursts[1].join()
        outcome["worker"] = {"pid": victim, "busy": busy, "respawned_s": respawned, "at": killed_at}
        at(3 / 4, after=time.monotonic() + 1)
        bursts[2].start()
        bursts[2].answered.wait(timeout=60)
        restarted_at = time.monotonic()
        outcome["postgres"] = {"restart_command_s": restart_postgres(options), "at": restarted_at}
        bursts[2].join()
        outcome["worker"]["until"] = restarted_at
        at(1, after=restarted_at + 5)  # the load goes on through the recovery
    locust.send_signal(signal.SIGTERM)
    locust.wait(timeout=60)
    outcome["measured_s"] = time.monotonic() - start
    if options.faults:
        outcome["postgres"]["until"] = time.monotonic()
        outcome["reissued"] = reissue(options, plan)
    probe.running = False
    probe.join()
    outcome["probe"] = probe
    return outcome


def restart_postgres(options) -> float:
    if options.postgres is not None:
        return options.postgres.pg_ctl("restart")
    version = sorted(os.listdir("/etc/postgresql"))[-1]
    started = time.monotonic()
    subprocess.run(["pg_ctlcluster", "--skip-systemctl-redirect", version, "main", "restart"], check=True)
    return time.monotonic() - started


def reissue(options, plan) -> dict:
    """Each calibration of the bursts that is not issued (its issue had no answer) issued again, as its signatory
    would; the answers."""
    from django.db import connection

    from calibration.models import Calibration

    connection.close()  # the bench's own connection did not survive the restart
    left = list(Calibration.objects.filter(pk__in=plan["to_sign"]).exclude(status=Calibration.Status.ISSUED)
                .values_list("pk", flat=True))
    client = session(options, plan["signatories"][0]) if left else None
    return {pk: issue(options, client, pk) for pk in left}


# --- 5. what was stored ---------------------------------------------------------


def report(options, plan, outcome) -> list[str]:
    print(f"\n{options.users} users, {options.workers} gunicorn workers, {outcome['measured_s']:.0f} s measured"
          + (", with faults" if options.faults else ""))
    stats = list(csv.DictReader(open(f"{outcome['prefix']}_stats.csv")))
    print(f"{'kind':34} {'requests':>8} {'fails':>6} {'req/s':>7} {'median':>7} {'p95':>6} {'p99':>6} {'max':>7}"
          "  (ms)")
    for row in stats:
        print(f"{row['Name']:34} {row['Request Count']:>8} {row['Failure Count']:>6} {float(row['Requests/s']):7.1f} "
              f"{row['50%']:>7} {row['95%']:>6} {row['99%']:>6} {float(row['Max Response Time']):7.0f}")
    failures = list(csv.DictReader(open(f"{outcome['prefix']}_failures.csv")))
    for row in failures:
        print(f"  failure: {row['Name']}: {row['Error']} x{row['Occurrences']}")
    for number, burst in enumerate(outcome["bursts"]):
        during = ("", ", a worker killed", ", PostgreSQL restarted")[number] if options.faults else ""
        print(f"burst {number + 1}{during}: {burst.seconds:.2f} s, uploads answered "
              f"{sorted(burst.uploads.values(), key=str)}, issues answered {sorted(burst.issues.values(), key=str)}")
    probe = outcome["probe"]

    def outages(since, until):
        found = ", ".join(f"{seconds:.1f} s from +{begun:.1f} s" for begun, seconds in probe.outages(since, until))
        slow = probe.slow(since, until)
        return (found or "never") + (f" (and waited over 2 s for {slow:.0f} s: a busy server)" if slow else "")

    if options.faults:
        worker, postgres = outcome["worker"], outcome["postgres"]
        respawned = f"{worker['respawned_s']:.2f} s" if worker["respawned_s"] is not None else "never (20 s)"
        print(f"worker: {worker['pid']} killed ({'while running' if worker['busy'] else 'idle'}), respawned after "
              f"{respawned}; /healthz failed {outages(worker['at'], worker['until'])}")
        print(f"postgres: restarted in {postgres['restart_command_s']:.2f} s; /healthz failed "
              f"{outages(postgres['at'], postgres['until'])}")
        print(f"issued again after the load: {outcome['reissued'] or 'none needed'}")
    else:
        print(f"/healthz failed {outages(0, float('inf'))}")
    problems = answers(options, failures) + check(options, plan, outcome)
    print("\nchecks: " + ("all passed" if not problems else "FAILED"))
    for problem in problems:
        print("  " + problem)
    return problems


FAULT_ERRORS = re.compile(r"\b503 Server Error|answered (503|0)\b|RemoteDisconnected|Connection(Reset|Refused|Aborted)"
                          r"|Connection aborted|BadStatusLine")


def answers(options, failures) -> list[str]:
    """A 500 anywhere; a failed request outside the faults; in them, one that is not a 503 or a cut connection."""
    problems = []
    log = (OUT / "load-access.log").read_text()
    errors = re.findall(r'" (5\d\d) ', log)
    counts = {code: errors.count(code) for code in sorted(set(errors))}
    print(f"access log: {len(log.splitlines())} requests, server errors {counts or 'none'}")
    if [code for code in errors if code != "503"]:
        problems.append(f"server errors other than 503 in the access log: {counts}")
    for row in failures:
        if not options.faults or not FAULT_ERRORS.search(row["Error"]):
            problems.append(f"failed requests: {row['Name']}: {row['Error']} x{row['Occurrences']}")
    return problems


def seeded_unsealed(plan, problem: str) -> bool:
    """Whether ``problem`` of verify_audit is a row that seed_lab wrote in bulk (without a seal)."""
    found = re.match(r"(\w[\w ]*?) (\d+): no seal in the audit log", problem)
    low, high = plan["seeded"].get(found.group(1), (0, -1)) if found else (0, -1)
    return found is not None and low <= int(found.group(2)) <= high


def check(options, plan, outcome) -> list[str]:
    from io import StringIO

    from django.core.management import call_command
    from django.db import connection
    from django.db.models import Count

    from audit.models import AuditEvent
    from calibration.models import Calibration, Reduction, RTable
    from common import storage
    from reports.models import Certificate, CertificateCounter

    connection.close()
    problems = []
    on_storage = set(storage.all_names("rtables"))

    def stored(digest: str) -> tuple[int, int, bool]:
        """Its r-tables, its upload events, and whether each r-table is whole (measurements, file; the file's
        bytes are verify_storage's)."""
        rows = list(RTable.objects.filter(sha256=digest))
        events = AuditEvent.objects.filter(kind=AuditEvent.Kind.UPLOAD, data__sha256=digest).count()
        return len(rows), events, all(row.measurements.exists() and row.stored_as in on_storage for row in rows)

    # the technicians' uploads under load
    log = [json.loads(line) for line in UPLOADS_LOG.read_text().splitlines()] if UPLOADS_LOG.exists() else []
    counted = {"answered 302": 0, "stored once": 0, "unanswered": 0, "unanswered, stored whole": 0}
    for entry in log:
        rows, events, whole = stored(entry["sha256"])
        if entry["status"] == 302:
            counted["answered 302"] += 1
            if (rows, events, whole) == (1, 1, True):
                counted["stored once"] += 1
            else:
                problems.append(f"upload {entry['sha256'][:12]} answered 302: stored {rows} times, {events} events")
        elif entry["status"] in (0, 503) and options.faults:
            counted["unanswered"] += 1
            counted["unanswered, stored whole"] += rows
            if rows > 1 or events != rows or not whole:
                problems.append(f"upload {entry['sha256'][:12]} without an answer ({entry['status']}): "
                                f"stored {rows} times, {events} events, whole: {whole}")
        else:
            problems.append(f"upload {entry['sha256'][:12]} answered {entry['status']}")
    print(f"uploads under load: {len(log)}, " + ", ".join(f"{name} {n}" for name, n in counted.items())
          + f"; lost {counted['answered 302'] - counted['stored once']}")

    # the bursts
    accepted = 0
    for number, burst in enumerate(outcome["bursts"]):
        faulted = options.faults and number > 0
        for k, status in sorted(burst.uploads.items()):
            rows, events, whole = stored(hashlib.sha256(burst_files(options, k)[0][1]).hexdigest())
            if refused(options, k):
                if (status != 400 and not (faulted and status in (None, 503))) or rows or events:
                    problems.append(f"refused upload {k}: answered {status}, yet left {rows} rows, {events} events")
            elif status == 302 or (faulted and status in (None, 503)):
                accepted += rows
                if (status == 302 and (rows, events, whole) != (1, 1, True)) or rows > 1 or events != rows \
                        or not whole:
                    problems.append(f"upload {k} answered {status}: stored {rows} times, {events} events, "
                                    f"whole: {whole}")
            else:
                problems.append(f"upload {k} answered {status}")
        for calibration, status in burst.issues.items():
            if status != 302 and not (faulted and status in (None, 503)):
                problems.append(f"issue of calibration {calibration} answered {status}")
    plate_rtables = RTable.objects.filter(plate=plan["burst_plate"])
    if plate_rtables.filter(diameter="I-II").count() != accepted or \
            plate_rtables.filter(superseded_at__isnull=True).count() != 2 or \
            Reduction.objects.filter(plate=plan["burst_plate"]).count() != accepted:
        problems.append("the burst plate's r-tables or reductions do not add up to the accepted uploads")
    issued = Calibration.objects.filter(pk__in=plan["to_sign"], status=Calibration.Status.ISSUED).count()
    certificates = Certificate.objects.filter(calibration__in=plan["to_sign"]).count()
    print(f"bursts: {accepted} uploads stored of {sum(len(b.uploads) for b in outcome['bursts'])}; "
          f"{issued} of {len(plan['to_sign'])} calibrations issued, {certificates} certificates")
    if issued != len(plan["to_sign"]) or certificates != len(plan["to_sign"]):
        problems.append(f"{issued} of {len(plan['to_sign'])} calibrations of the bursts issued, "
                        f"with {certificates} certificates")

    numbers = sorted(Certificate.objects.filter(revision=0).values_list("number", flat=True))
    for counter in CertificateCounter.objects.all():
        of_year = [n for n in numbers if n.startswith(f"CAL-{counter.year}-")]
        if of_year != [f"CAL-{counter.year}-{i:04d}" for i in range(1, counter.last + 1)]:
            problems.append(f"certificate numbers of {counter.year} have duplicates or gaps: {of_year}")
    print(f"certificates: {len(numbers)} numbers, {numbers[0]} … {numbers[-1]}")
    if RTable.objects.annotate(n=Count("measurements")).filter(n=0).exists():
        problems.append("an r-table without its measurements (half-written)")
    if Reduction.objects.annotate(n=Count("rtables")).filter(n=0).exists():
        problems.append("a reduction without its r-tables (half-written)")
    if Certificate.objects.exclude(calibration__status=Calibration.Status.ISSUED).exists():
        problems.append("a certificate whose calibration is not issued")
    for command in ("verify_audit", "verify_storage"):
        out, err = StringIO(), StringIO()
        try:
            call_command(command, stdout=out, stderr=err)
            print(out.getvalue().strip().splitlines()[-1])
        except SystemExit:
            found = err.getvalue().strip().splitlines()
            others = [line for line in found if not seeded_unsealed(plan, line)]
            if others:
                problems += [f"{command}: {line}" for line in others]
            else:  # seed_lab writes in bulk, outside the services: its rows have no seals
                print(f"{command}: nothing but the {len(found):,} rows seed_lab wrote in bulk reported unsealed")
    return problems


if __name__ == "__main__":
    main()
