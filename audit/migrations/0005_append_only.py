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


def forwards(apps, schema_editor):
    connection = schema_editor.connection
    if connection.vendor == "postgresql":
        schema_editor.execute(f"REVOKE UPDATE, DELETE ON {EVENTS} FROM PUBLIC, CURRENT_USER")
    elif connection.vendor == "sqlite":
        schema_editor.execute(f"CREATE TRIGGER {TRIGGER} BEFORE UPDATE ON {EVENTS} "
                              "BEGIN SELECT RAISE(ABORT, 'the audit log is append-only'); END")


def backwards(apps, schema_editor):
    connection = schema_editor.connection
    if connection.vendor == "postgresql":
        schema_editor.execute(f"GRANT UPDATE, DELETE ON {EVENTS} TO CURRENT_USER")
    elif connection.vendor == "sqlite":
        schema_editor.execute(f"DROP TRIGGER IF EXISTS {TRIGGER}")


class Migration(migrations.Migration):

    dependencies = [
        ("audit", "0004_sign_failed_kind"),
    ]

    operations = [migrations.RunPython(forwards, backwards, elidable=False)]
