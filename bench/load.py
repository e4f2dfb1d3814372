"""Load, concurrency and fault tests of the production configuration on PostgreSQL.

    .venv/bin/pip install -r requirements-bench.txt
    .venv/bin/python bench/load.py [--plates 100000] [--duration 60] [--users 50] [--faults]

1. Seeds a scratch PostgreSQL database (``calibration_load`` on 127.0.0.1,
   flushed first) with ``seed_lab`` (10,000 cameras, 100,000 plates), and
   through the services: staff, technician, signatory and customer accounts,
   200 reduced plates, 20 issued certificates, 5 accepted calibrations.
2. Serves it with gunicorn (4 workers, ``config.settings.production``) on
   127.0.0.1:8765, files in ``bench/out/load-media``.
3. Runs ``bench/locustfile.py`` headless for ``--duration`` seconds with
   ``--users`` users (customers : staff : technicians = 4 : 4 : 1).
4. At a third of the run, the burst: 20 clients upload r-tables to the same
   plate (15 valid, 5 refused) and 5 signatories issue certificates, all at
   once. With ``--faults`` instead: at a third a gunicorn worker is killed
   (SIGKILL, its own pid), at two thirds PostgreSQL is restarted; a probe
   asks ``/healthz`` every 0.1 s and times each outage.
5. Afterwards checks what was stored: every accepted upload exactly once,
   nothing of a refused one, certificate numbers without duplicates or gaps,
   every r-table with its measurements and every reduction with its r-tables,
   ``verify_audit`` and ``verify_storage``.

Bounded: only 127.0.0.1, one run of ``--duration`` seconds, ``--users`` users.
Run by hand, never by the test suite.
"""

import argparse
import csv
import hashlib
import json
import os
import secrets
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import requests
from scratch import ROOT, plain_http_cookie_jar, scratch_django

OUT = ROOT / "bench" / "out"
MEDIA = OUT / "load-media"
PLAN_FILE = OUT / "load-plan.json"
BIND = "127.0.0.1:8765"
HOST = f"http://{BIND}"
PROXY = {"X-Forwarded-Proto": "https", "Origin": f"https://{BIND}", "Referer": f"https://{BIND}/"}
PASSWORD = "load-test-password-2026"
SEED = ROOT / "calibration" / "demo" / "seed-plate-1A"
PG_URL = "postgres://calibration:calibration@127.0.0.1:5432/calibration_load"
BURST_UPLOADS, BURST_REFUSED, SIGNATORIES = 20, 5, 5


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--database-url", default=PG_URL)
    parser.add_argument("--cameras", type=int, default=10_000)
    parser.add_argument("--plates", type=int, default=100_000)
    parser.add_argument("--duration", type=int, default=60)
    parser.add_argument("--users", type=int, default=50)
    parser.add_argument("--workers", type=int, default=4)
    parser.add_argument("--faults", action="store_true", help="kill a worker and restart PostgreSQL during the load")
    options = parser.parse_args()
    if "127.0.0.1" not in options.database_url and "localhost" not in options.database_url:
        sys.exit("load.py runs against 127.0.0.1 only")

    OUT.mkdir(parents=True, exist_ok=True)
    shutil.rmtree(MEDIA, ignore_errors=True)
    os.environ["MEDIA_ROOT"] = str(MEDIA)
    os.environ["AUDIT_KEYS"] = LOAD_AUDIT_KEYS  # the servers' key, so that the final checks can verify their events
    subprocess.run(["bash", str(ROOT / "scripts" / "postgres-setup.sh")], check=True,
                   env={**os.environ, "PG_DATABASE": options.database_url.rsplit("/", 1)[1]}, stdout=subprocess.DEVNULL)
    plan = prepare(options)
    PLAN_FILE.write_text(json.dumps(plan))

    from django.db import connection

    connection.close()
    server = serve(options)
    try:
        outcome = run(options, plan, server)
    finally:
        server.send_signal(signal.SIGTERM)
        server.wait(timeout=30)
    connection.close()
    report(options, plan, outcome)


# --- 1. the lab ---------------------------------------------------------------


def prepare(options) -> dict:
    started = time.perf_counter()
    scratch_django(options.database_url)
    from django.contrib.auth.models import Group, User
    from django.core.management import call_command

    from calibration import plots
    from calibration import services as lab
    from calibration.models import Calibration, Camera, Plate
    from equipment.models import CalibratorConfiguration
    from reports import services
    from reports.models import CustomerMembership

    call_command("seed_lab", cameras=options.cameras, plates=options.plates, stdout=open(os.devnull, "w"))
    print(f"seeded {Plate.objects.count():,} plates, {Camera.objects.count():,} cameras "
          f"in {time.perf_counter() - started:.0f} s")

    def account(name, group):
        user = User.objects.create_user(name, password=PASSWORD, first_name=name.capitalize(), last_name="Load")
        user.groups.add(Group.objects.get_or_create(name=group)[0])
        return user

    staff = [account(f"staff{i}", "Reviewer") for i in range(1, 6)]
    technicians = [account(f"tech{i}", "Technician") for i in range(1, 6)]
    reviewer = account("reviewer", "Reviewer")
    signatories = [account(f"sign{i}", "Signatory") for i in range(1, SIGNATORIES + 1)]
    configuration = CalibratorConfiguration.objects.get()
    seed_files = [lab.UploadedFile(name, (SEED / name).read_bytes()) for name in ("I-II.csv", "III-IV.csv")]

    in_progress = Plate.objects.filter(calibration__status=Calibration.Status.IN_PROGRESS).order_by("pk")
    reduced = list(in_progress[:200])
    for plate in reduced:  # as a technician's upload does, figures drawn by the page that follows it
        reduction = lab.rtables_upload(plate=plate, files=seed_files, user=technicians[0])
        plots.plate_figures(reduction.result)
    upload_plates = list(in_progress[200:400].values_list("pk", flat=True))

    def new_calibration(camera, label="1A", upload=True):
        calibration = Calibration.objects.create(camera=camera, configuration=configuration,
                                                 technician=technicians[0])
        plate = Plate.objects.create(calibration=calibration, label=label)
        if upload:
            lab.rtables_upload(plate=plate, files=seed_files, user=technicians[0])
        return calibration, plate

    def accept(calibration):
        services.calibration_submit(calibration=calibration, user=technicians[0])
        services.calibration_review(calibration=calibration, user=reviewer, accept=True)

    customers = []
    for i, camera in enumerate(Camera.objects.order_by("pk")[:200:10], start=1):  # one camera of 20 customers
        calibration, _ = new_calibration(camera)
        accept(calibration)
        certificate = services.certificate_issue(calibration=calibration, user=signatories[0], password=PASSWORD)
        user = account(f"customer{i:02d}", "Customer")
        CustomerMembership.objects.create(user=user, customer=camera.customer)
        customers.append({"username": user.username, "camera": camera.pk, "number": certificate.number})
    to_sign = []
    for camera in Camera.objects.order_by("pk")[1:6]:
        calibration, _ = new_calibration(camera)
        accept(calibration)
        to_sign.append(calibration.pk)
    _, burst_plate = new_calibration(Camera.objects.order_by("pk")[6], label="burst", upload=False)
    print(f"lab ready in {time.perf_counter() - started:.0f} s")
    return {
        "password": PASSWORD,
        "staff": [u.username for u in staff],
        "technicians": [u.username for u in technicians],
        "signatories": [u.username for u in signatories],
        "customers": customers,
        "reduced_plates": [p.pk for p in reduced],
        "calibrations": list(Calibration.objects.order_by("-pk").values_list("pk", flat=True)[:200]),
        "upload_plates": upload_plates,
        "rtables": {f.name: f.content.decode() for f in seed_files},
        "to_sign": to_sign,
        "burst_plate": burst_plate.pk,
    }


# --- 2. the server ------------------------------------------------------------

LOAD_AUDIT_KEYS = "load:" + "y" * 40  # a scratch laboratory's audit key


def server_environment(options) -> dict:
    return {**os.environ, "DJANGO_SETTINGS_MODULE": "config.settings.production",
            "DJANGO_SECRET_KEY": "load-test-only-" + "x" * 40, "DJANGO_ALLOWED_HOSTS": "127.0.0.1",
            "SITE_URL": "http://127.0.0.1",
            "AUDIT_KEYS": LOAD_AUDIT_KEYS, "LAB_ADDRESS": "1 Load Road, Bench Town",
            "DJANGO_SSL_REDIRECT": "0", "DATABASE_URL": options.database_url, "MEDIA_ROOT": str(MEDIA)}


def serve(options) -> subprocess.Popen:
    env = server_environment(options)
    python = ROOT / ".venv" / "bin" / "python"
    subprocess.run([str(python), "manage.py", "collectstatic", "--no-input", "-v", "0"], cwd=ROOT, env=env, check=True)
    server = subprocess.Popen(
        [str(ROOT / ".venv" / "bin" / "gunicorn"), "config.wsgi:application", "--bind", BIND,
         "--workers", str(options.workers), "--timeout", "60", "--access-logfile", str(OUT / "load-access.log"),
         "--error-logfile", str(OUT / "load-error.log")],
        cwd=ROOT, env=env, stdout=open(OUT / "load-app.log", "w"), stderr=subprocess.STDOUT)
    for _ in range(100):
        try:
            if requests.get(f"{HOST}/healthz", timeout=1).ok:
                return server
        except requests.RequestException:
            pass
        time.sleep(0.2)
    server.kill()
    sys.exit(f"gunicorn did not answer on {HOST}; see {OUT / 'load-error.log'}")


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


# --- 3-4. the load, the burst, the faults --------------------------------------


def session(username: str) -> requests.Session:
    client = requests.Session()
    client.headers.update(PROXY)
    client.cookies = plain_http_cookie_jar()
    page = client.get(f"{HOST}/accounts/login/", timeout=30)
    token = page.text.split('name="csrfmiddlewaretoken" value="', 1)[1].split('"', 1)[0]
    answer = client.post(f"{HOST}/accounts/login/", allow_redirects=False, timeout=30,
                         data={"username": username, "password": PASSWORD, "csrfmiddlewaretoken": token})
    assert answer.status_code == 302, (username, answer.status_code)
    return client


def burst_files(k: int) -> list[tuple[str, bytes]]:
    """Client k's two r-tables: valid ones differ in their last r by k + 1 µm; refused ones have a bad number."""
    first = (SEED / "I-II.csv").read_bytes()
    if k >= BURST_UPLOADS - BURST_REFUSED:
        first = first.replace(b"117.234", f"117.2x{k}".encode())
    else:
        first = first.replace(b"153.690", f"{153.690 + (k + 1) / 1000:.3f}".encode())
    return [("I-II.csv", first), ("III-IV.csv", (SEED / "III-IV.csv").read_bytes())]


def burst(plan) -> dict:
    """20 uploads to one plate and 5 issues, released together by a barrier."""
    uploaders = [session(plan["technicians"][k % len(plan["technicians"])]) for k in range(BURST_UPLOADS)]
    signers = [session(name) for name in plan["signatories"]]
    barrier = threading.Barrier(BURST_UPLOADS + SIGNATORIES)
    uploads, issues = {}, {}

    def upload(k):
        client = uploaders[k]
        files = [("files", (name, content, "text/csv")) for name, content in burst_files(k)]
        barrier.wait()
        answer = client.post(f"{HOST}/plates/{plan['burst_plate']}/rtables/", files=files, allow_redirects=False,
                             data={"fit_min_deg": "20", "cfl_criterion": "balanced", "once": secrets.token_hex(16),
                                   "csrfmiddlewaretoken": client.cookies.get("csrftoken")}, timeout=60)
        uploads[k] = answer.status_code

    def issue(k):
        client = signers[k]
        barrier.wait()
        answer = client.post(f"{HOST}/calibrations/{plan['to_sign'][k]}/issue/", allow_redirects=False, timeout=60,
                             data={"password": PASSWORD, "once": secrets.token_hex(16),
                                   "csrfmiddlewaretoken": client.cookies.get("csrftoken")})
        issues[k] = answer.status_code

    threads = [threading.Thread(target=upload, args=(k,)) for k in range(BURST_UPLOADS)]
    threads += [threading.Thread(target=issue, args=(k,)) for k in range(SIGNATORIES)]
    started = time.perf_counter()
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    return {"uploads": uploads, "issues": issues, "seconds": time.perf_counter() - started}


class Probe(threading.Thread):
    """Asks /healthz every 0.1 s; keeps (time, ok)."""

    def __init__(self):
        super().__init__(daemon=True)
        self.samples, self.running = [], True

    def run(self):
        while self.running:
            t = time.monotonic()
            try:
                ok = requests.get(f"{HOST}/healthz", timeout=2).status_code == 200
            except requests.RequestException:
                ok = False
            self.samples.append((t, ok))
            time.sleep(max(0.0, 0.1 - (time.monotonic() - t)))

    def recovery_after(self, moment: float) -> tuple[float, float]:
        """Seconds of failed probes after ``moment``, and when (s after it) the first good probe came."""
        after = [(t, ok) for t, ok in self.samples if t >= moment]
        failed = [t for t, ok in after if not ok]
        if not failed:
            return 0.0, 0.0
        back = next((t for t, ok in after if ok and t > failed[0]), None)
        return (len(failed) * 0.1, (back - moment) if back else float("inf"))


def run(options, plan, server) -> dict:
    env = {**os.environ, "LOAD_PLAN": str(PLAN_FILE)}
    prefix = OUT / ("load-faults" if options.faults else "load")
    spawn = max(5, options.users // 4)
    ramp = options.users / spawn + 15  # logins (PBKDF2) of every user, then the stats start again
    locust = subprocess.Popen(
        [str(ROOT / ".venv" / "bin" / "locust"), "-f", str(ROOT / "bench" / "locustfile.py"), "--headless",
         "-u", str(options.users), "-r", str(spawn), "-t", f"{int(ramp + options.duration)}s", "--reset-stats",
         "--host", HOST, "--csv", str(prefix), "--only-summary", "--loglevel", "WARNING"],
        cwd=ROOT, env=env, stdout=open(f"{prefix}-locust.log", "w"), stderr=subprocess.STDOUT)
    outcome = {"prefix": str(prefix)}
    time.sleep(ramp + options.duration / 3)
    if options.faults:
        probe = Probe()
        probe.start()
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
        outcome["worker"] = {"pid": victim, "busy": busy, "respawned_s": respawned,
                             "probe": probe.recovery_after(killed_at)}
        time.sleep(max(0.0, options.duration / 3 - (time.monotonic() - killed_at)))
        version = sorted(os.listdir("/etc/postgresql"))[-1]
        restarted_at = time.monotonic()
        subprocess.run(["pg_ctlcluster", "--skip-systemctl-redirect", version, "main", "restart"], check=True)
        restart_s = time.monotonic() - restarted_at
        time.sleep(12)
        outcome["postgres"] = {"restart_command_s": restart_s, "probe": probe.recovery_after(restarted_at)}
        probe.running = False
    else:
        outcome["burst"] = burst(plan)
    locust.wait(timeout=options.duration + ramp + 120)
    return outcome


# --- 5. what was stored ---------------------------------------------------------


def report(options, plan, outcome):
    print(f"\n{options.users} users, {options.workers} gunicorn workers, {options.duration} s measured"
          + (", with faults" if options.faults else ""))
    stats = list(csv.DictReader(open(f"{outcome['prefix']}_stats.csv")))
    print(f"{'kind':34} {'requests':>8} {'fails':>6} {'req/s':>7} {'median':>7} {'p95':>6} {'max':>7}  (ms)")
    for row in stats:
        print(f"{row['Name']:34} {row['Request Count']:>8} {row['Failure Count']:>6} {float(row['Requests/s']):7.1f} "
              f"{row['50%']:>7} {row['95%']:>6} {float(row['Max Response Time']):7.0f}")
    failures = list(csv.DictReader(open(f"{outcome['prefix']}_failures.csv")))
    for row in failures:
        print(f"  failure: {row['Name']}: {row['Error']} x{row['Occurrences']}")
    if "burst" in outcome:
        b = outcome["burst"]
        print(f"\nburst in {b['seconds']:.2f} s: uploads answered {sorted(b['uploads'].values())}, "
              f"issues answered {sorted(b['issues'].values())}")
    for fault in ("worker", "postgres"):
        if fault in outcome:
            failed_s, back_s = outcome[fault]["probe"]
            extra = (f"worker {outcome[fault]['pid']} killed ({'while running' if outcome[fault]['busy'] else 'idle'}),"
                     f" respawned after {outcome[fault]['respawned_s']:.2f} s"
                     if fault == "worker" else
                     f"pg_ctlcluster restart took {outcome[fault]['restart_command_s']:.2f} s")
            print(f"{fault}: {extra}; /healthz failed for {failed_s:.1f} s, answered again {back_s:.2f} s after")
    problems = check(plan, outcome)
    print("\nchecks: " + ("all passed" if not problems else "FAILED"))
    for problem in problems:
        print("  " + problem)


def check(plan, outcome) -> list[str]:
    from io import StringIO

    from django.core.management import call_command
    from django.db.models import Count

    from audit.models import AuditEvent
    from calibration.models import Calibration, Reduction, RTable
    from common import storage
    from reports.models import Certificate, CertificateCounter

    problems = []
    if "burst" in outcome:
        uploads = outcome["burst"]["uploads"]
        for k, status in sorted(uploads.items()):
            digest = hashlib.sha256(burst_files(k)[0][1]).hexdigest()
            stored = RTable.objects.filter(sha256=digest)
            events = AuditEvent.objects.filter(kind=AuditEvent.Kind.UPLOAD, data__sha256=digest).count()
            on_storage = storage.name_for("rtables", digest, ".csv") in storage.all_names("rtables")
            if k < BURST_UPLOADS - BURST_REFUSED:
                if status != 302 or stored.count() != 1 or events != 1 or not on_storage or \
                        storage.read(stored.get().stored_as, digest) != burst_files(k)[0][1]:
                    problems.append(f"upload {k}: answered {status}, stored {stored.count()} times, {events} events")
            elif status != 400 or stored.exists() or events or on_storage:
                problems.append(f"refused upload {k}: answered {status}, yet left {stored.count()} rows, "
                                f"{events} events, file stored: {on_storage}")
        plate_rtables = RTable.objects.filter(plate=plan["burst_plate"])
        accepted = sum(1 for s in uploads.values() if s == 302)
        if plate_rtables.filter(diameter="I-II").count() != accepted or \
                plate_rtables.filter(superseded_at__isnull=True).count() != 2 or \
                Reduction.objects.filter(plate=plan["burst_plate"]).count() != accepted:
            problems.append("the burst plate's r-tables or reductions do not add up to the accepted uploads")
        issued = Calibration.objects.filter(pk__in=plan["to_sign"], status=Calibration.Status.ISSUED).count()
        if issued != SIGNATORIES or Certificate.objects.filter(calibration__in=plan["to_sign"]).count() != SIGNATORIES:
            problems.append(f"{issued} of {SIGNATORIES} calibrations signed at once were issued")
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
            problems.append(f"{command}: {err.getvalue().strip()}")
    return problems


if __name__ == "__main__":
    main()
