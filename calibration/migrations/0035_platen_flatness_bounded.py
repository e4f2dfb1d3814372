"""The stated inputs take their validators from the core's one declaration (issue #32): finite, within the bounds
the adjustment accepts. Validators only: no change to the tables."""

import django.core.validators
import equipment.models
from django.db import migrations, models


class Migration(migrations.Migration):

    dependencies = [
        ('calibration', '0034_move_to_accounts_and_equipment'),
    ]

    operations = [
        migrations.AlterField(
            model_name='camera',
            name='platen_flatness_mm',
            field=models.FloatField(blank=True, help_text="Standard uncertainty of the platen's flatness as recorded for this camera (mm): one dome common to every plate of its calibrations. Empty: the laboratory's LAB_PLATEN_FLATNESS_MM.", null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(0.0), django.core.validators.MaxValueValidator(1.0)]),
        ),
        migrations.AlterField(
            model_name='historicalcamera',
            name='platen_flatness_mm',
            field=models.FloatField(blank=True, help_text="Standard uncertainty of the platen's flatness as recorded for this camera (mm): one dome common to every plate of its calibrations. Empty: the laboratory's LAB_PLATEN_FLATNESS_MM.", null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(0.0), django.core.validators.MaxValueValidator(1.0)]),
        ),
    ]
