"""Seals over the camera's recorded platen flatness (calibration/migrations/0031): each camera, and each of its
history rows, gets a seal with what its newest seal lacks (audit/seals.py, ``complete``)."""

from django.db import migrations


def forward(apps, schema_editor):
    from audit import seals

    for model in seals.sealed_models(apps.get_model):
        if model._meta.model_name in ("camera", "historicalcamera"):
            for obj in model.objects.order_by("pk"):
                seals.complete(obj)


class Migration(migrations.Migration):
    dependencies = [
        ("audit", "0008_never_deleted"),
        ("calibration", "0031_camera_platen_flatness"),
    ]
    operations = [migrations.RunPython(forward, migrations.RunPython.noop)]
