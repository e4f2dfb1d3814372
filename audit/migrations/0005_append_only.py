"""The audit log is append-only in the database itself, not only by the application's habit (issue #23).

On PostgreSQL the application's role loses UPDATE and DELETE on the events (it keeps INSERT and SELECT, and
TRUNCATE, which Django's flush and a restore's pg_restore --clean use); on SQLite, which has no roles, a
trigger refuses an UPDATE of an event. The owner of the tables can give the privilege back or drop the
trigger: that is DDL an insider must do on purpose, and what they then change the keyed chain and the
anchors still reveal (verify_audit). Production runs the application as a role that does not own the
tables (README, "Production"), so that it cannot.
"""

from django.db import migrations

EVENTS = "calibration_auditevent"
TRIGGER = "audit_events_are_append_only"


def guard(execute, vendor: str) -> None:
    """Take UPDATE and DELETE on the events away (PostgreSQL), or refuse an UPDATE (SQLite); ``execute`` runs
    one SQL statement (a schema editor's, or a cursor's: the insider tests lift and restore the guard)."""
    if vendor == "postgresql":
        execute(f"REVOKE UPDATE, DELETE ON {EVENTS} FROM PUBLIC, CURRENT_USER")
    elif vendor == "sqlite":
        execute(f"DROP TRIGGER IF EXISTS {TRIGGER}")
        execute(f"CREATE TRIGGER {TRIGGER} BEFORE UPDATE ON {EVENTS} "
                "BEGIN SELECT RAISE(ABORT, 'the audit log is append-only'); END")


def lift(execute, vendor: str) -> None:
    """What the tables' owner can do: give UPDATE and DELETE back, or drop the trigger."""
    if vendor == "postgresql":
        execute(f"GRANT UPDATE, DELETE ON {EVENTS} TO CURRENT_USER")
    elif vendor == "sqlite":
        execute(f"DROP TRIGGER IF EXISTS {TRIGGER}")


def forwards(apps, schema_editor):
    guard(schema_editor.execute, schema_editor.connection.vendor)


def backwards(apps, schema_editor):
    lift(schema_editor.execute, schema_editor.connection.vendor)


class Migration(migrations.Migration):

    dependencies = [
        ("audit", "0004_sign_failed_kind"),
    ]

    operations = [migrations.RunPython(forwards, backwards, elidable=False)]
