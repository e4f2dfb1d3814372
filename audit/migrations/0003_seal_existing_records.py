"""Seal the records that existed before seals were kept (audit/seals.py): one seal event each, from the records
as they are at the upgrade, so that verify_audit checks them from then on."""

from django.db import migrations


def forward(apps, schema_editor):
    from audit import seals

    for model in seals.sealed_models(apps.get_model):
        for obj in model.objects.order_by("pk"):
            seals.seal(obj)


class Migration(migrations.Migration):
    dependencies = [
        ("audit", "0002_event_kinds"),
        ("calibration", "0026_rate_window"),
        ("reports", "0010_revision_event"),
        ("auth", "0012_alter_user_first_name_max_length"),
    ]
    operations = [migrations.RunPython(forward, migrations.RunPython.noop)]
