"""Uploaded files leave the database for Django's file storage (calibration/storage.py).

Each file's bytes are written to the storage under their SHA-256, checked,
and the row keeps the name; its history rows get the same name.
"""

from django.db import migrations, models

from calibration import storage


def _move(model, historical, folder, field):
    for row in model.objects.all().iterator():
        content = bytes(getattr(row, field))
        name, digest = storage.store(folder, content, _suffix(row))
        if digest != row.sha256:
            raise RuntimeError(f"{model.__name__} {row.pk}: its bytes do not match its SHA-256; not moved")
        model.objects.filter(pk=row.pk).update(stored_as=name)
        historical.objects.filter(id=row.pk).update(stored_as=name)


def _suffix(row):
    name = getattr(row, "file_name", "")
    return "." + name.rsplit(".", 1)[1].lower() if "." in name else ".pdf"


def move_files(apps, schema_editor):
    _move(apps.get_model("calibration", "CalibratorConfiguration"),
          apps.get_model("calibration", "HistoricalCalibratorConfiguration"), "calibrators", "content")
    _move(apps.get_model("calibration", "RTable"), apps.get_model("calibration", "HistoricalRTable"),
          "rtables", "content")


class Migration(migrations.Migration):

    dependencies = [
        ('calibration', '0007_more_history'),
    ]

    operations = [
        migrations.AddField(
            model_name='calibratorconfiguration',
            name='stored_as',
            field=models.CharField(default='', editable=False, help_text='Its name in the file storage', max_length=200),
            preserve_default=False,
        ),
        migrations.AddField(
            model_name='historicalcalibratorconfiguration',
            name='stored_as',
            field=models.CharField(default='', editable=False, help_text='Its name in the file storage', max_length=200),
            preserve_default=False,
        ),
        migrations.AddField(
            model_name='rtable',
            name='stored_as',
            field=models.CharField(default='', editable=False, help_text='Its name in the file storage', max_length=200),
            preserve_default=False,
        ),
        migrations.AddField(
            model_name='historicalrtable',
            name='stored_as',
            field=models.CharField(default='', editable=False, help_text='Its name in the file storage', max_length=200),
            preserve_default=False,
        ),
        migrations.RunPython(move_files, migrations.RunPython.noop, elidable=False),
        migrations.RemoveField(model_name='calibratorconfiguration', name='content'),
        migrations.RemoveField(model_name='rtable', name='content'),
    ]
