"""The database's own guard on the audit log, and the check that says when it does not hold (issue #29, 6).

On PostgreSQL production runs the application as a role that owns nothing (scripts/postgres-app-role.sql):
this test connects as that role (made by scripts/postgres-setup.sh) and finds UPDATE, DELETE and TRUNCATE of
the events refused and ``check --deploy``'s check silent, while the tables' owner (the test suite's own role)
is named by it. On SQLite the triggers are the guard: removed, the check names them."""

import subprocess
from pathlib import Path

import pytest
from django.db import DatabaseError, connection
from django.db.utils import ConnectionHandler

from audit import append_only
from audit.apps import append_only_check

ROOT = Path(__file__).resolve().parents[2]
APP_ROLE = "calibration_app"  # scripts/postgres-setup.sh


def as_app_role():
    """A second connection to the test database, as the application's role of the production recipe."""
    settings = {**connection.settings_dict, "USER": APP_ROLE, "PASSWORD": APP_ROLE}
    return ConnectionHandler({"default": settings})["default"]


def grant_as_the_recipe_does():
    db = connection.settings_dict
    url = f"postgresql://{db['USER']}:{db['PASSWORD']}@{db['HOST'] or '127.0.0.1'}:{db['PORT'] or 5432}/{db['NAME']}"
    done = subprocess.run(["psql", url, "-q", "-v", f"app_role={APP_ROLE}", "-f",
                           str(ROOT / "scripts" / "postgres-app-role.sql")], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr


@pytest.mark.django_db(transaction=True)
def test_the_check_names_an_application_connection_that_can_change_the_log(table_owner_guard):
    if connection.vendor == "postgresql":
        # the suite's role owns the tables, as a one-role installation would: named, with what it holds
        found = [warning.msg for warning in append_only_check(None)]
        assert any("owns calibration_auditevent" in message for message in found), found
        assert any("TRUNCATE" in message for message in found), found
        grant_as_the_recipe_does()
        app = as_app_role()
        try:
            assert append_only.weaknesses(app) == []
            for statement in ("UPDATE calibration_auditevent SET username = 'mallory'",
                              "DELETE FROM calibration_auditevent", "TRUNCATE calibration_auditevent"):
                with pytest.raises(DatabaseError, match="permission denied"), app.cursor() as cursor:
                    cursor.execute(statement)  # autocommit: each refused on its own
            with app.cursor() as cursor:  # what the application does need
                cursor.execute("SELECT has_table_privilege('calibration_auditevent', 'INSERT'), "
                               "has_table_privilege('calibration_auditevent', 'SELECT'), "
                               "has_table_privilege('calibration_customer', 'UPDATE')")
                assert cursor.fetchone() == (True, True, True)
        finally:
            app.close()
    else:
        assert append_only_check(None) == [] and append_only.guarded(connection)
        with connection.cursor() as cursor:
            cursor.execute("DROP TRIGGER audit_events_are_never_deleted")
        found = [warning.msg for warning in append_only_check(None)]
        assert len(found) == 1 and "triggers that refuse an UPDATE and a DELETE" in found[0]
        append_only.guard(connection.cursor().execute, "sqlite")
        assert append_only_check(None) == []
        with connection.cursor() as cursor:  # a trigger of the same name that does nothing is no guard
            cursor.execute("DROP TRIGGER audit_events_are_never_deleted")
            cursor.execute("CREATE TRIGGER audit_events_are_never_deleted BEFORE DELETE ON calibration_auditevent "
                           "WHEN 0 BEGIN SELECT 1; END")
        assert len(append_only_check(None)) == 1


@pytest.fixture
def table_owner_guard(transactional_db):
    yield
    with connection.cursor() as cursor:
        append_only.guard(cursor.execute, connection.vendor)
