"""The stated inputs take their validators from the core's one declaration (issue #32): finite, within the bounds
the adjustment accepts. Validators only: no change to the tables."""

import django.core.validators
import equipment.models
from django.db import migrations, models


class Migration(migrations.Migration):

    dependencies = [
        ('equipment', '0001_initial'),
    ]

    operations = [
        migrations.AlterField(
            model_name='calibratorconfiguration',
            name='decentring_mm',
            field=models.FloatField(blank=True, help_text="Stated bound on the lens's decentring profile at the largest angle (mm); not determined from radial r-tables", null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(0.0), django.core.validators.MaxValueValidator(1.0)]),
        ),
        migrations.AlterField(
            model_name='calibratorconfiguration',
            name='expansion_ppm_per_k',
            field=models.FloatField(blank=True, help_text="Expansion of the plate glass less that of the comparator's scale (ppm/K)", null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(-100.0), django.core.validators.MaxValueValidator(100.0)]),
        ),
        migrations.AlterField(
            model_name='calibratorconfiguration',
            name='flatness_mm',
            field=models.FloatField(blank=True, help_text="Standard uncertainty of each plate's emulsion dome (mm)", null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(0.0), django.core.validators.MaxValueValidator(1.0)]),
        ),
        migrations.AlterField(
            model_name='calibratorconfiguration',
            name='scale_ppm',
            field=models.FloatField(blank=True, help_text="Standard uncertainty of the comparator's scale (ppm)", null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(0.0), django.core.validators.MaxValueValidator(10000.0)]),
        ),
        migrations.AlterField(
            model_name='calibratorconfiguration',
            name='u_beta_deg',
            field=models.FloatField(blank=True, help_text='Standard uncertainty of each calibrated collimator angle (degrees)', null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(0.0), django.core.validators.MaxValueValidator(1.0)]),
        ),
        migrations.AlterField(
            model_name='calibratorconfiguration',
            name='u_center_mm',
            field=models.FloatField(blank=True, help_text='Standard uncertainty of pointing the central image (mm)', null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(0.0), django.core.validators.MaxValueValidator(1.0)]),
        ),
        migrations.AlterField(
            model_name='calibratorconfiguration',
            name='u_r_mm',
            field=models.FloatField(blank=True, help_text='Standard uncertainty of one measured r (mm)', null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(1e-06), django.core.validators.MaxValueValidator(1.0)]),
        ),
        migrations.AlterField(
            model_name='calibratorconfiguration',
            name='u_temperature_c',
            field=models.FloatField(blank=True, help_text="Standard uncertainty of the plates' temperature on the comparator (°C)", null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(0.0), django.core.validators.MaxValueValidator(100.0)]),
        ),
        migrations.AlterField(
            model_name='calibratorconfiguration',
            name='u_tip_repeat_deg',
            field=models.FloatField(blank=True, help_text="Standard uncertainty, per component, of each plate's own set-up tip about the common one (degrees)", null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(0.0), django.core.validators.MaxValueValidator(1.0)]),
        ),
        migrations.AlterField(
            model_name='equipmentcertificate',
            name='flatness_mm',
            field=models.FloatField(blank=True, help_text="A comparator's: standard uncertainty of its stage's flatness, per plate (mm)", null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(0.0), django.core.validators.MaxValueValidator(1.0)]),
        ),
        migrations.AlterField(
            model_name='equipmentcertificate',
            name='repeatability_mm',
            field=models.FloatField(blank=True, help_text="A comparator's: standard uncertainty of one measured r (mm)", null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(1e-06), django.core.validators.MaxValueValidator(1.0)]),
        ),
        migrations.AlterField(
            model_name='equipmentcertificate',
            name='scale_ppm',
            field=models.FloatField(blank=True, help_text="A comparator's: standard uncertainty of its scale (ppm)", null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(0.0), django.core.validators.MaxValueValidator(10000.0)]),
        ),
        migrations.AlterField(
            model_name='historicalcalibratorconfiguration',
            name='decentring_mm',
            field=models.FloatField(blank=True, help_text="Stated bound on the lens's decentring profile at the largest angle (mm); not determined from radial r-tables", null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(0.0), django.core.validators.MaxValueValidator(1.0)]),
        ),
        migrations.AlterField(
            model_name='historicalcalibratorconfiguration',
            name='expansion_ppm_per_k',
            field=models.FloatField(blank=True, help_text="Expansion of the plate glass less that of the comparator's scale (ppm/K)", null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(-100.0), django.core.validators.MaxValueValidator(100.0)]),
        ),
        migrations.AlterField(
            model_name='historicalcalibratorconfiguration',
            name='flatness_mm',
            field=models.FloatField(blank=True, help_text="Standard uncertainty of each plate's emulsion dome (mm)", null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(0.0), django.core.validators.MaxValueValidator(1.0)]),
        ),
        migrations.AlterField(
            model_name='historicalcalibratorconfiguration',
            name='scale_ppm',
            field=models.FloatField(blank=True, help_text="Standard uncertainty of the comparator's scale (ppm)", null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(0.0), django.core.validators.MaxValueValidator(10000.0)]),
        ),
        migrations.AlterField(
            model_name='historicalcalibratorconfiguration',
            name='u_beta_deg',
            field=models.FloatField(blank=True, help_text='Standard uncertainty of each calibrated collimator angle (degrees)', null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(0.0), django.core.validators.MaxValueValidator(1.0)]),
        ),
        migrations.AlterField(
            model_name='historicalcalibratorconfiguration',
            name='u_center_mm',
            field=models.FloatField(blank=True, help_text='Standard uncertainty of pointing the central image (mm)', null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(0.0), django.core.validators.MaxValueValidator(1.0)]),
        ),
        migrations.AlterField(
            model_name='historicalcalibratorconfiguration',
            name='u_r_mm',
            field=models.FloatField(blank=True, help_text='Standard uncertainty of one measured r (mm)', null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(1e-06), django.core.validators.MaxValueValidator(1.0)]),
        ),
        migrations.AlterField(
            model_name='historicalcalibratorconfiguration',
            name='u_temperature_c',
            field=models.FloatField(blank=True, help_text="Standard uncertainty of the plates' temperature on the comparator (°C)", null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(0.0), django.core.validators.MaxValueValidator(100.0)]),
        ),
        migrations.AlterField(
            model_name='historicalcalibratorconfiguration',
            name='u_tip_repeat_deg',
            field=models.FloatField(blank=True, help_text="Standard uncertainty, per component, of each plate's own set-up tip about the common one (degrees)", null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(0.0), django.core.validators.MaxValueValidator(1.0)]),
        ),
        migrations.AlterField(
            model_name='historicalequipmentcertificate',
            name='flatness_mm',
            field=models.FloatField(blank=True, help_text="A comparator's: standard uncertainty of its stage's flatness, per plate (mm)", null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(0.0), django.core.validators.MaxValueValidator(1.0)]),
        ),
        migrations.AlterField(
            model_name='historicalequipmentcertificate',
            name='repeatability_mm',
            field=models.FloatField(blank=True, help_text="A comparator's: standard uncertainty of one measured r (mm)", null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(1e-06), django.core.validators.MaxValueValidator(1.0)]),
        ),
        migrations.AlterField(
            model_name='historicalequipmentcertificate',
            name='scale_ppm',
            field=models.FloatField(blank=True, help_text="A comparator's: standard uncertainty of its scale (ppm)", null=True, validators=[equipment.models.finite, django.core.validators.MinValueValidator(0.0), django.core.validators.MaxValueValidator(10000.0)]),
        ),
    ]
