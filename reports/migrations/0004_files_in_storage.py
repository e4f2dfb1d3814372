"""Issued PDFs leave the database for Django's file storage (calibration/storage.py)."""

from django.db import migrations, models

from calibration import storage


def move_files(apps, schema_editor):
    Certificate = apps.get_model("reports", "Certificate")
    Historical = apps.get_model("reports", "HistoricalCertificate")
    for row in Certificate.objects.all().iterator():
        name, digest = storage.store("certificates", bytes(row.pdf), ".pdf")
        if digest != row.sha256:
            raise RuntimeError(f"certificate {row.pk}: its PDF does not match its SHA-256; not moved")
        Certificate.objects.filter(pk=row.pk).update(stored_as=name)
        Historical.objects.filter(id=row.pk).update(stored_as=name)


class Migration(migrations.Migration):

    dependencies = [
        ('reports', '0003_more_history'),
        ('calibration', '0008_files_in_storage'),
    ]

    operations = [
        migrations.AddField(
            model_name='certificate',
            name='stored_as',
            field=models.CharField(default='', editable=False, help_text="Its PDF's name in the file storage", max_length=200),
            preserve_default=False,
        ),
        migrations.AddField(
            model_name='historicalcertificate',
            name='stored_as',
            field=models.CharField(default='', editable=False, help_text="Its PDF's name in the file storage", max_length=200),
            preserve_default=False,
        ),
        migrations.RunPython(move_files, migrations.RunPython.noop, elidable=False),
        migrations.RemoveField(model_name='certificate', name='pdf'),
    ]
