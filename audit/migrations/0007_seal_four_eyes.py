"""Seals over the facts four eyes added (calibration/migrations/0030): every authorisation's confirmation, the
administer authorisations of today's lab administrators, and who invited each staff account; and over the
history rows of calibrations, specifications and authorisations, on which who contributed to a calibration
rests. Each record gets a seal with what its newest seal lacks (audit/seals.py, ``complete``)."""

from django.db import migrations


def forward(apps, schema_editor):
    from audit import seals

    for model in seals.sealed_models(apps.get_model):
        for obj in model.objects.order_by("pk"):
            seals.complete(obj)


class Migration(migrations.Migration):
    dependencies = [
        ("audit", "0006_seal_every_field"),
        ("calibration", "0030_four_eyes_grants"),
    ]
    operations = [migrations.RunPython(forward, migrations.RunPython.noop)]
