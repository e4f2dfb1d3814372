"""The staff's and the equipment records leave the records app's state for the accounts and equipment apps
(issue #32): their tables stay as they are, with every row; the foreign keys that point to them point to
their new models. The content types follow (their permissions and admin log entries with them); the audit
log keeps naming the records as it always has (audit/log.py, LOG_NAMES)."""

import django.db.models.deletion
from django.db import migrations, models


MOVED = {"accounts": ("staffprofile", "historicalstaffprofile", "authorisation", "historicalauthorisation", "apitoken",
                      "ratewindow"),
         "equipment": ("calibrator", "historicalcalibrator", "calibratorconfiguration",
                       "historicalcalibratorconfiguration", "collimator", "historicalcollimator", "equipment",
                       "historicalequipment", "equipmentcertificate", "historicalequipmentcertificate")}


def content_types_follow(apps, schema_editor):
    """Each moved model's content type to its new app (none yet on a new database: they are made after)."""
    ContentType = apps.get_model("contenttypes", "ContentType")
    for app, models in MOVED.items():
        for model in models:
            old = ContentType.objects.filter(app_label="calibration", model=model)
            if old.exists():  # a migrate of one app before may have made a new one: the old one (with the
                # permissions and admin history that point to it) is the one kept
                ContentType.objects.filter(app_label=app, model=model).delete()
                old.update(app_label=app)


def content_types_return(apps, schema_editor):
    ContentType = apps.get_model("contenttypes", "ContentType")
    for app, models in MOVED.items():
        ContentType.objects.filter(app_label=app, model__in=models).update(app_label="calibration")


class Migration(migrations.Migration):

    dependencies = [
        ('calibration', '0033_camera_platen_evidence'),
        ('accounts', '0001_initial'),
        ('equipment', '0001_initial'),
        ('contenttypes', '0002_remove_content_type_name'),
    ]

    operations = [
        migrations.SeparateDatabaseAndState(state_operations=[
            migrations.RemoveField(
                model_name='apitoken',
                name='user',
            ),
            migrations.RemoveField(
                model_name='authorisation',
                name='confirmed_by',
            ),
            migrations.RemoveField(
                model_name='authorisation',
                name='granted_by',
            ),
            migrations.RemoveField(
                model_name='authorisation',
                name='revoked_by',
            ),
            migrations.RemoveField(
                model_name='authorisation',
                name='user',
            ),
            migrations.RemoveField(
                model_name='historicalcalibratorconfiguration',
                name='calibrator',
            ),
            migrations.RemoveField(
                model_name='calibratorconfiguration',
                name='calibrator',
            ),
            migrations.RemoveField(
                model_name='calibratorconfiguration',
                name='created_by',
            ),
            migrations.AlterField(
                model_name='calibration',
                name='configuration',
                field=models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='calibrations', to='equipment.calibratorconfiguration'),
            ),
            migrations.RemoveField(
                model_name='historicalcollimator',
                name='configuration',
            ),
            migrations.AlterField(
                model_name='historicalreduction',
                name='configuration',
                field=models.ForeignKey(blank=True, db_constraint=False, null=True, on_delete=django.db.models.deletion.DO_NOTHING, related_name='+', to='equipment.calibratorconfiguration'),
            ),
            migrations.RemoveField(
                model_name='collimator',
                name='configuration',
            ),
            migrations.AlterField(
                model_name='historicalcalibration',
                name='configuration',
                field=models.ForeignKey(blank=True, db_constraint=False, null=True, on_delete=django.db.models.deletion.DO_NOTHING, related_name='+', to='equipment.calibratorconfiguration'),
            ),
            migrations.AlterField(
                model_name='reduction',
                name='configuration',
                field=models.ForeignKey(on_delete=django.db.models.deletion.PROTECT, related_name='reductions', to='equipment.calibratorconfiguration'),
            ),
            migrations.RemoveField(
                model_name='equipmentcertificate',
                name='equipment',
            ),
            migrations.RemoveField(
                model_name='historicalequipmentcertificate',
                name='equipment',
            ),
            migrations.AlterField(
                model_name='calibration',
                name='thermometer',
                field=models.ForeignKey(blank=True, help_text='The thermometer that gave the temperature', limit_choices_to={'kind': 'thermometer'}, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='+', to='equipment.equipment'),
            ),
            migrations.AlterField(
                model_name='historicalcalibration',
                name='thermometer',
                field=models.ForeignKey(blank=True, db_constraint=False, help_text='The thermometer that gave the temperature', limit_choices_to={'kind': 'thermometer'}, null=True, on_delete=django.db.models.deletion.DO_NOTHING, related_name='+', to='equipment.equipment'),
            ),
            migrations.AlterField(
                model_name='calibration',
                name='comparator',
                field=models.ForeignKey(blank=True, help_text='The comparator that measured the plates', limit_choices_to={'kind': 'comparator'}, null=True, on_delete=django.db.models.deletion.PROTECT, related_name='+', to='equipment.equipment'),
            ),
            migrations.AlterField(
                model_name='historicalcalibration',
                name='comparator',
                field=models.ForeignKey(blank=True, db_constraint=False, help_text='The comparator that measured the plates', limit_choices_to={'kind': 'comparator'}, null=True, on_delete=django.db.models.deletion.DO_NOTHING, related_name='+', to='equipment.equipment'),
            ),
            migrations.RemoveField(
                model_name='equipmentcertificate',
                name='created_by',
            ),
            migrations.RemoveField(
                model_name='historicalauthorisation',
                name='confirmed_by',
            ),
            migrations.RemoveField(
                model_name='historicalauthorisation',
                name='granted_by',
            ),
            migrations.RemoveField(
                model_name='historicalauthorisation',
                name='history_user',
            ),
            migrations.RemoveField(
                model_name='historicalauthorisation',
                name='revoked_by',
            ),
            migrations.RemoveField(
                model_name='historicalauthorisation',
                name='user',
            ),
            migrations.RemoveField(
                model_name='historicalcalibrator',
                name='history_user',
            ),
            migrations.RemoveField(
                model_name='historicalcalibratorconfiguration',
                name='created_by',
            ),
            migrations.RemoveField(
                model_name='historicalcalibratorconfiguration',
                name='history_user',
            ),
            migrations.RemoveField(
                model_name='historicalcollimator',
                name='history_user',
            ),
            migrations.RemoveField(
                model_name='historicalequipment',
                name='history_user',
            ),
            migrations.RemoveField(
                model_name='historicalequipmentcertificate',
                name='created_by',
            ),
            migrations.RemoveField(
                model_name='historicalequipmentcertificate',
                name='history_user',
            ),
            migrations.RemoveField(
                model_name='historicalstaffprofile',
                name='history_user',
            ),
            migrations.RemoveField(
                model_name='historicalstaffprofile',
                name='invited_by',
            ),
            migrations.RemoveField(
                model_name='historicalstaffprofile',
                name='user',
            ),
            migrations.DeleteModel(
                name='RateWindow',
            ),
            migrations.RemoveField(
                model_name='staffprofile',
                name='invited_by',
            ),
            migrations.RemoveField(
                model_name='staffprofile',
                name='user',
            ),
            migrations.DeleteModel(
                name='ApiToken',
            ),
            migrations.DeleteModel(
                name='Authorisation',
            ),
            migrations.DeleteModel(
                name='Calibrator',
            ),
            migrations.DeleteModel(
                name='Collimator',
            ),
            migrations.DeleteModel(
                name='CalibratorConfiguration',
            ),
            migrations.DeleteModel(
                name='Equipment',
            ),
            migrations.DeleteModel(
                name='EquipmentCertificate',
            ),
            migrations.DeleteModel(
                name='HistoricalAuthorisation',
            ),
            migrations.DeleteModel(
                name='HistoricalCalibrator',
            ),
            migrations.DeleteModel(
                name='HistoricalCalibratorConfiguration',
            ),
            migrations.DeleteModel(
                name='HistoricalCollimator',
            ),
            migrations.DeleteModel(
                name='HistoricalEquipment',
            ),
            migrations.DeleteModel(
                name='HistoricalEquipmentCertificate',
            ),
            migrations.DeleteModel(
                name='HistoricalStaffProfile',
            ),
            migrations.DeleteModel(
                name='StaffProfile',
            ),
        ]),
        migrations.RunPython(content_types_follow, content_types_return),
    ]
