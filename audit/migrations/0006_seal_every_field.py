"""Seals cover every field of their records, and more records (audit/seals.py): the calibrations, their
specifications and model-check decisions, the workflow's events, equipment and customer memberships. Each
record gets a seal with what its newest seal lacks, keeping what that seal said (a change made outside the
application before the upgrade is still found); a record never sealed gets its first."""

from django.db import migrations


def forward(apps, schema_editor):
    from audit import seals

    for model in seals.sealed_models(apps.get_model):
        for obj in model.objects.order_by("pk"):
            seals.complete(obj)


class Migration(migrations.Migration):
    dependencies = [
        ("audit", "0005_append_only"),
        ("calibration", "0029_keyed_api_tokens"),
        ("reports", "0012_acceptance_evaluation"),
        ("auth", "0012_alter_user_first_name_max_length"),
    ]
    operations = [migrations.RunPython(forward, migrations.RunPython.noop)]
