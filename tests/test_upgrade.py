"""A laboratory's database made before the staff's and the equipment records moved to their own apps (issue
#32) migrates forward with nothing lost: the demo lab made by the code of that commit, with its certificates,
seals and audit chain, keeps every row of every table, its audit log verifies and every issued certificate
re-verifies, on the engine the suite runs on (SQLite, or the PostgreSQL server of CI). Columns added since keep
every earlier column of every row as it was (#33: each certificate's DCC UUID, each customer's address parts),
and the audit log only grows, by the seals that take the new facts."""

import hashlib
import io
import secrets
import subprocess
import sys
import tarfile
from pathlib import Path

import pytest
from django.db import connection

from tests.servers import ROOT, production_environment

# The last commit before the move: its code makes the database, ours migrates it.
BEFORE_THE_MOVE = "11701db4f98fbe8a8e8872c28750c100f5313cbd"
# What the migration changes: its own record, and the moved models' content types (their app's name).
CHANGED = {"django_migrations", "django_content_type"}
MOVED = {"accounts": {"staffprofile", "historicalstaffprofile", "authorisation", "historicalauthorisation",
                      "apitoken", "ratewindow"},
         "equipment": {"calibrator", "historicalcalibrator", "calibratorconfiguration",
                       "historicalcalibratorconfiguration", "collimator", "historicalcollimator", "equipment",
                       "historicalequipment", "equipmentcertificate", "historicalequipmentcertificate"}}


def _tree_at(commit: str, where: Path) -> Path:
    """The repository's files at ``commit`` (from its git history, as a fresh clone holds it)."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", commit], capture_output=True)
    assert archive.returncode == 0, f"commit {commit} is not in this clone's history: {archive.stderr.decode()}"
    with tarfile.open(fileobj=io.BytesIO(archive.stdout)) as tar:
        tar.extractall(where, filter="data")
    return where


def _database(tmp_path):
    """A new, empty database on the suite's engine: its URL, how to read every table of it, how to drop it."""
    if connection.vendor == "sqlite":
        path = tmp_path / "lab.sqlite3"

        def tables():
            import sqlite3

            with sqlite3.connect(path) as db:
                names = [row[0] for row in db.execute("SELECT name FROM sqlite_master WHERE type = 'table' "
                                                      "AND name NOT LIKE 'sqlite_%'")]
                return {name: _columns_and_rows(db.execute(f'SELECT * FROM "{name}" ORDER BY 1')) for name in names}
        return f"sqlite:///{path}", tables, lambda: None
    import psycopg

    settings = connection.settings_dict
    name = f"upgrade_{secrets.token_hex(4)}"
    server = dict(host=settings["HOST"], port=settings["PORT"] or 5432, user=settings["USER"],
                  password=settings["PASSWORD"])
    with psycopg.connect(dbname="postgres", autocommit=True, **server) as admin:
        admin.execute(f'CREATE DATABASE "{name}"')

    def tables():
        with psycopg.connect(dbname=name, **server) as db:
            names = [row[0] for row in db.execute("SELECT tablename FROM pg_tables WHERE schemaname = 'public'")]
            return {table: _columns_and_rows(db.execute(f'SELECT * FROM "{table}" ORDER BY 1')) for table in names}

    def drop():
        with psycopg.connect(dbname="postgres", autocommit=True, **server) as admin:
            admin.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')
    url = f"postgres://{server['user']}:{server['password']}@{server['host']}:{server['port']}/{name}"
    return url, tables, drop


def _manage(tree: Path, env: dict, *args: str) -> str:
    done = subprocess.run([sys.executable, "manage.py", *args], cwd=tree, env=env, capture_output=True, text=True,
                          timeout=900)
    assert done.returncode == 0, f"manage.py {' '.join(args)} in {tree}: {done.stdout[-3000:]}{done.stderr[-3000:]}"
    return done.stdout


def _digest(rows) -> str:
    return hashlib.sha256(repr(rows).encode()).hexdigest()


def _columns_and_rows(cursor) -> tuple[list[str], list]:
    return [column[0] for column in cursor.description], list(cursor)


def _as_before(table, columns: list[str]) -> list:
    """A table's rows as they read in ``columns`` (those it had before): a column added since left out."""
    names, rows = table
    index = [names.index(name) for name in columns]
    return [tuple(row[i] for i in index) for row in rows]


# Added since the move, and what they hold: their own rows are checked apart (below).
ADDED_COLUMNS = {"reports_certificate": {"dcc_uuid"}, "reports_historicalcertificate": {"dcc_uuid"},
                 "calibration_customer": {"street", "post_code", "city", "country"},
                 "calibration_historicalcustomer": {"street", "post_code", "city", "country"}}


# slow (subprocesses), but no server: it runs beside the servers' worker, not after it
@pytest.mark.slow
@pytest.mark.django_db
def test_a_database_made_before_the_move_migrates_with_every_row_and_still_verifies(tmp_path):
    old_tree = _tree_at(BEFORE_THE_MOVE, tmp_path / "before")
    url, tables, drop = _database(tmp_path)
    try:
        env = {**production_environment(tmp_path), "DATABASE_URL": url,
               "DJANGO_SETTINGS_MODULE": "config.settings.base"}
        _manage(old_tree, env, "demo_signer", str(tmp_path / "signing"))
        env.update(SIGNING_KEY_FILE=str(tmp_path / "signing" / "signer.key"),
                   SIGNING_CERT_FILE=str(tmp_path / "signing" / "signer.pem"),
                   SIGNING_CHAIN_FILE=str(tmp_path / "signing" / "chain.pem"))
        # migrate and load_demo as `make run` calls them (in one process, to start Django once), and an API
        # token of a device, issued before the move, which keeps working after it
        key = _manage(old_tree, env, "shell", "-c", (
            "from django.core.management import call_command; call_command('migrate', '--no-input'); "
            "call_command('load_demo'); "
            "from django.contrib.auth.models import User; from calibration.services import token_issue; "
            "print(token_issue(user=User.objects.get(username='tech'))[1])")).splitlines()[-1]
        before = tables()
        assert len(before["reports_certificate"][1]) >= 1 and len(before["calibration_authorisation"][1]) >= 4
        assert len(before["calibration_calibrator"][1]) >= 1 and len(before["calibration_auditevent"][1]) > 100

        _manage(ROOT, env, "migrate", "--no-input")
        after = tables()

        # every table of before is there, with every row as it was in every column it had; only the migration's
        # own tables differ, and the audit log, which only grows
        assert set(after) == set(before)
        for name, columns in ADDED_COLUMNS.items():
            assert set(after[name][0]) - set(before[name][0]) == columns, name
        changed = {name for name, (columns, rows) in before.items()
                   if _digest(rows) != _digest(_as_before(after[name], columns))}
        grown = {"calibration_auditevent", "calibration_auditchain"}
        assert changed <= CHANGED | grown, f"rows changed by the migration in {sorted(changed - CHANGED - grown)}"
        events = _as_before(after["calibration_auditevent"], before["calibration_auditevent"][0])
        assert events[:len(before["calibration_auditevent"][1])] == before["calibration_auditevent"][1]
        names = after["calibration_auditevent"][0]
        added = [dict(zip(names, row, strict=True)) for row in after["calibration_auditevent"][1][
            len(before["calibration_auditevent"][1]):]]
        assert added and {(e["kind"], e["object_type"]) for e in added} <= {("seal", "reports.certificate"),
                                                                           ("seal", "calibration.customer")}
        certificates = after["reports_certificate"]
        uuids = [row[certificates[0].index("dcc_uuid")] for row in certificates[1]]
        assert len(set(uuids)) == len(uuids) and all(uuids)  # a UUID of its own for every issued revision
        types = {(row[1], row[2]) for row in after["django_content_type"][1]}
        assert {(app, model) for app, models in MOVED.items() for model in models} <= types
        assert not {("calibration", model) for models in MOVED.values() for model in models} & types
        # In one process (Django started once): the moved records read through their new models, as many as
        # their tables hold; the old token's owner; the audit chain, its seals and every issued certificate
        # checked as before the move (verify_audit and reverify exit non-zero on a finding: _manage fails).
        lines = _manage(ROOT, env, "shell", "-c", (
            "from accounts.models import Authorisation, StaffProfile; "
            "from equipment.models import Calibrator, CalibratorConfiguration, Collimator, Equipment; "
            "print('counts', Authorisation.objects.count(), StaffProfile.objects.count(), Calibrator.objects.count(), "
            "CalibratorConfiguration.objects.count(), Collimator.objects.count(), Equipment.objects.count()); "
            "from accounts.tokens import HashedTokenAuthentication; "
            f"print('owner', HashedTokenAuthentication().authenticate_credentials({key!r})[0].username); "
            "from django.core.management import call_command; "
            "call_command('verify_audit'); call_command('reverify', '--all')")).splitlines()
        said = {line.split()[0]: line.split()[1:] for line in lines if line.startswith(("counts ", "owner "))}
        assert said["counts"] == [str(len(before[f"calibration_{name}"][1])) for name in (
            "authorisation", "staffprofile", "calibrator", "calibratorconfiguration", "collimator", "equipment")]
        assert said["owner"] == ["tech"]
        assert any("intact" in line.lower() for line in lines), lines[-20:]
    finally:
        drop()
