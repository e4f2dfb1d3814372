"""What the benchmarks share: a scratch database (made anew, migrated, Django set up), the ``--smoke`` size,
staff made through the services, a fresh calibration like the demo's, a PostgreSQL server of the bench's own.

Not a bench itself: imported by the others (``scripts/bench_smoke.py`` runs them all at smoke size)."""

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "out"
DEMO = ROOT / "calibration" / "demo"


def parse(parser: argparse.ArgumentParser, **smoke) -> argparse.Namespace:
    """The options; with ``--smoke`` the sizes ``smoke`` instead of the defaults (options given still win):
    a run of seconds that checks the bench still works and its assertions hold, its figures not meant to
    be read."""
    parser.add_argument("--smoke", action="store_true",
                        help="a quick run that checks the bench works: " + ", ".join(
                            f"--{name.replace('_', '-')} {value}" for name, value in smoke.items()))
    options = parser.parse_args()
    if options.smoke:
        parser.set_defaults(**smoke)
        options = parser.parse_args()
    return options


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
    return f"sqlite:///{OUT / name}"


def demo_signer() -> None:
    """Sign as ``make run``'s demo does, with a demo CA and timestamp authority of the benches' own (unless a
    key is named): PAdES-B-T, the timestamp and the check of the signed PDF timed with the signature."""
    if not os.environ.get("SIGNING_KEY_FILE"):
        sys.path.insert(0, str(ROOT))
        from reports.demo_keys import environment, make_demo_signer, make_demo_tsa

        os.environ.update(environment({**make_demo_signer(OUT / "signing", "Bench Laboratory"),
                                       **make_demo_tsa(OUT / "signing", "Bench Laboratory")}))


def staff(username: str, *roles: str, password: str, **names):
    """A lab account with ``roles`` and their work authorised from today, as the command line makes one
    (``accounts.services.account_create``, no second administrator to confirm)."""
    from accounts import services

    return services.account_create(username=username, roles=roles, password=password, **names)


def demo_calibration(template, serial: str, technician, customer=None):
    """A calibration like the demo's draft ``template`` (its configuration, dates, temperature and equipment:
    ready once its model check is decided), of a copy of its camera with serial ``serial`` (so that no two
    drafts are the same document; of ``customer``, default the same), with the paper's plates 1A and 2B
    uploaded and reduced: through the services, as the technician's pages make one."""
    from calibration import services as lab
    from calibration.models import Camera

    camera = template.camera
    camera = lab.record_create(model=Camera, user=technician, fields={
        **{field.name: getattr(camera, field.name) for field in Camera._meta.concrete_fields if field.name != "id"},
        "serial": serial, **({"customer": customer} if customer is not None else {})})
    calibration = lab.calibration_create(technician=technician, user=technician, fields={
        "camera": camera, **{name: getattr(template, name) for name in (
            "configuration", "received_on", "calibrated_on", "temperature_c", "comparator", "thermometer")}})
    for label, orientation in (("1A", 0.0), ("2B", 180.0)):
        plate = lab.plate_create(calibration=calibration, label=label, orientation_deg=orientation, user=technician)
        folder = DEMO / f"seed-plate-{label}"
        lab.rtables_upload(plate=plate, user=technician, files=[
            lab.UploadedFile(name, (folder / name).read_bytes()) for name in ("I-II.csv", "III-IV.csv")])
    return calibration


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


class Postgres:
    """A PostgreSQL server of the bench's own: a new cluster in a temporary folder on 127.0.0.1:``port`` (trust,
    for the scratch role ``bench``), so that a bench may restart it without touching the machine's server or
    anybody's test run on it; removed when stopped, its log kept as ``log``. Run as root, the server runs as the
    ``postgres`` user (initdb refuses root), in a folder that user may reach wherever the clone is."""

    def __init__(self, port: int, database: str, log: Path):
        self.port, self.database, self.log = port, database, log
        self.url = f"postgres://bench@127.0.0.1:{port}/{database}"
        found = shutil.which("initdb")
        if found is None:
            try:
                found = str(Path(subprocess.run(["pg_config", "--bindir"], capture_output=True, text=True,
                                                check=True).stdout.strip()) / "initdb")
            except (OSError, subprocess.CalledProcessError):
                found = None
        if found is None or not Path(found).exists():
            sys.exit("PostgreSQL's server programs (initdb, pg_ctl) are not installed: apt-get install postgresql")
        self.bin = Path(found).resolve().parent
        self.as_postgres = ["runuser", "-u", "postgres", "--"] if os.getuid() == 0 else []
        self.folder = None

    def _run(self, *command: str):
        subprocess.run([*self.as_postgres, *command], check=True, stdout=subprocess.DEVNULL)

    def start(self) -> "Postgres":
        self.folder = Path(tempfile.mkdtemp(prefix=f"bench-pg-{self.port}-"))
        if self.as_postgres:
            shutil.chown(self.folder, "postgres", "postgres")
        data = self.folder / "data"
        self._run(str(self.bin / "initdb"), "-D", str(data), "-U", "bench", "--auth=trust", "-E", "UTF8",
                  "--no-sync")
        with open(data / "postgresql.conf", "a") as conf:  # a scratch server: speed over durability
            conf.write(f"listen_addresses = '127.0.0.1'\nport = {self.port}\nunix_socket_directories = "
                       f"'{self.folder}'\nfsync = off\nsynchronous_commit = off\nfull_page_writes = off\n"
                       "max_connections = 200\n")
        self.pg_ctl("start")
        self._run(str(self.bin / "createdb"), "-h", "127.0.0.1", "-p", str(self.port), "-U", "bench", self.database)
        return self

    def pg_ctl(self, action: str) -> float:
        """``pg_ctl start``, ``restart`` (fast: connections cut, transactions in flight rolled back) or
        ``stop``, waiting until it is done; its seconds."""
        started = time.monotonic()
        self._run(str(self.bin / "pg_ctl"), "-D", str(self.folder / "data"), "-l", str(self.folder / "server.log"),
                  "-m", "fast", "-w", "-t", "60", action)
        return time.monotonic() - started

    def stop(self) -> None:
        if self.folder is None:
            return
        try:
            if (self.folder / "data" / "postmaster.pid").exists():
                self.pg_ctl("stop")
        finally:
            if (self.folder / "server.log").exists():
                shutil.copyfile(self.folder / "server.log", self.log)
            shutil.rmtree(self.folder, ignore_errors=True)
            self.folder = None
