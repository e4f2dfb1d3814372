"""On SQLite triggers now refuse a DELETE and an INSERT OR REPLACE of an audit event as well as an UPDATE
(audit/append_only.py): the events after the newest anchor can no longer be cut off, nor one rewritten in
place, with one statement. PostgreSQL's privileges are as 0005 left them."""

from django.db import migrations


def forwards(apps, schema_editor):
    from audit import append_only

    append_only.guard(schema_editor.execute, schema_editor.connection.vendor)


def backwards(apps, schema_editor):
    if schema_editor.connection.vendor == "sqlite":
        schema_editor.execute("DROP TRIGGER IF EXISTS audit_events_are_never_deleted")
        schema_editor.execute("DROP TRIGGER IF EXISTS audit_events_are_never_replaced")


class Migration(migrations.Migration):
    dependencies = [("audit", "0007_seal_four_eyes")]
    operations = [migrations.RunPython(forwards, backwards, elidable=False)]
