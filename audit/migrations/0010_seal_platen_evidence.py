"""Seals over the camera's recorded evidence for its platen flatness (calibration/migrations/0033): each camera
gets a seal with what its newest seal lacks (audit/seals.py, ``complete``)."""

from django.db import migrations


def forward(apps, schema_editor):
    from audit import seals

    for model in seals.sealed_models(apps.get_model):
        if model._meta.model_name == "camera":
            for obj in model.objects.order_by("pk"):
                seals.complete(obj)


class Migration(migrations.Migration):
    dependencies = [
        ("audit", "0009_seal_platen_flatness"),
        ("calibration", "0033_camera_platen_evidence"),
    ]
    operations = [migrations.RunPython(forward, migrations.RunPython.noop)]
