"""Each issued revision's DCC UUID (reports/dcc.py ``unique_identifier``): a new one for every existing row, and
its history rows the same. Only the database's column is written: no stored file (PDF or DCC) is read or
rewritten, so every revision issued before keeps the bytes and SHA-256 it was issued with (its DCC states the
"CAL-YYYY-NNNN-revN" identifier it was issued with). The seals take the new fact in audit/migrations/0013."""

import uuid

from django.db import migrations, models


def forward(apps, schema_editor):
    certificate, history = apps.get_model("reports", "Certificate"), apps.get_model("reports", "HistoricalCertificate")
    for pk in certificate.objects.order_by("pk").values_list("pk", flat=True):
        value = uuid.uuid4()
        # update(), not save(): nothing but the new column changes, and no signal seals half a migration
        certificate.objects.filter(pk=pk).update(dcc_uuid=value)
        history.objects.filter(id=pk).update(dcc_uuid=value)
    for pk in history.objects.filter(dcc_uuid__isnull=True).values_list("history_id", flat=True):
        history.objects.filter(history_id=pk).update(dcc_uuid=uuid.uuid4())  # none expected: a row of no certificate


class Migration(migrations.Migration):

    dependencies = [
        ('reports', '0013_decision_requested'),
    ]

    operations = [
        migrations.AddField(
            model_name='certificate',
            name='dcc_uuid',
            field=models.UUIDField(editable=False, null=True),
        ),
        migrations.AddField(
            model_name='historicalcertificate',
            name='dcc_uuid',
            field=models.UUIDField(editable=False, null=True),
        ),
        migrations.RunPython(forward, migrations.RunPython.noop),
        migrations.AlterField(
            model_name='certificate',
            name='dcc_uuid',
            field=models.UUIDField(default=uuid.uuid4, editable=False, unique=True),
        ),
        migrations.AlterField(
            model_name='historicalcertificate',
            name='dcc_uuid',
            field=models.UUIDField(db_index=True, default=uuid.uuid4, editable=False),
        ),
    ]
