"""Seals over each certificate's DCC UUID (reports/migrations/0014) and each customer's address parts
(calibration/migrations/0036): every such record gets a seal with what its newest seal lacks (audit/seals.py,
``complete``), keeping what that seal said of the rest."""

from django.db import migrations


def forward(apps, schema_editor):
    from audit import seals

    for model in seals.sealed_models(apps.get_model):
        if model._meta.label_lower in ("reports.certificate", "calibration.customer"):
            for obj in model.objects.order_by("pk"):
                seals.complete(obj)


class Migration(migrations.Migration):
    dependencies = [
        ("audit", "0012_decision_kinds"),
        ("calibration", "0036_customer_address_parts"),
        ("reports", "0014_certificate_dcc_uuid"),
    ]
    operations = [migrations.RunPython(forward, migrations.RunPython.noop)]
