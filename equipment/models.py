"""The laboratory's equipment: the calibrators and their configurations (the collimator angles of one
calibrator file, as received), the comparators and thermometers, and their calibration certificates and due
dates (ISO/IEC 17025 6.4, 6.5). The tables keep the names they had in the records app (issue #32)."""

import math

from django.conf import settings
from django.core.exceptions import ValidationError
from django.core.validators import MaxValueValidator, MinValueValidator
from django.db import models
from django.db.models import Q
from django.urls import reverse
from simple_history.models import HistoricalRecords

from calibration.reduction.adjustment.stated import BY_NAME, CONFIGURATION, stated_by
from common.files import ReceivedFile


class Calibrator(models.Model):
    name = models.CharField(max_length=200)
    serial = models.CharField(max_length=100, unique=True)
    location = models.CharField(max_length=200, blank=True)

    history = HistoricalRecords(table_name="calibration_historicalcalibrator")

    class Meta:
        db_table = "calibration_calibrator"  # its table since before the move (issue #32)
        ordering = ["name"]

    def __str__(self):
        return f"{self.name} ({self.serial})"

    def get_absolute_url(self):
        return reverse("calibration:calibrator", args=[self.pk])


def finite(value) -> None:
    """A stated value is a finite number (NaN and infinity pass the bounds' comparisons)."""
    if value is not None and not math.isfinite(value):
        raise ValidationError("Enter a finite number.")


def bounded(name: str) -> list:
    """The validators of a stated input's field, from its declaration (calibration.reduction's ``INPUTS``):
    finite, within its bounds (the adjustment refuses what they refuse)."""
    spec = BY_NAME[name]
    return [finite, MinValueValidator(spec.minimum), MaxValueValidator(spec.maximum)]


def _stated_inputs() -> type[models.Model]:
    """The fields of the inputs a calibrator configuration states (calibration.reduction's ``INPUTS``), each
    empty for the laboratory's setting (LAB_U_R_MM, ...; README, "Uncertainty")."""
    fields = {spec.name: models.FloatField(null=True, blank=True, help_text=spec.meaning, validators=bounded(spec.name))
              for spec in stated_by(CONFIGURATION)}
    meta = type("Meta", (), {"abstract": True})
    return type("StatedInputs", (models.Model,), {"__module__": __name__, "Meta": meta, **fields})


StatedInputs = _stated_inputs()


class CalibratorConfiguration(ReceivedFile, StatedInputs):
    """The collimator angles of a calibrator from one calibrator file, as received.

    Angles are revised by a new configuration; reductions keep the one they used.
    """

    calibrator = models.ForeignKey(Calibrator, on_delete=models.PROTECT, related_name="configurations")
    traceability = models.TextField(blank=True, help_text="Reference of the calibrator's own calibration")
    calibrated_on = models.DateField(null=True, blank=True)
    calibration_due = models.DateField(null=True, blank=True,
                                       help_text="When the calibrator's own calibration falls due: no calibration "
                                                 "after it is certified on this configuration")
    # The calibrator's own calibration certificate, which gave these angles: who issued it, its number, and its
    # file as received (kept like every received file: by its SHA-256, never edited).
    certificate_issuer = models.CharField(max_length=200, blank=True, help_text="Who calibrated the calibrator")
    certificate_number = models.CharField(max_length=100, blank=True)
    certificate_file_name = models.CharField(max_length=255, blank=True)
    certificate_stored_as = models.CharField(max_length=200, blank=True, editable=False)
    certificate_sha256 = models.CharField(max_length=64, blank=True)
    created_at = models.DateTimeField(auto_now_add=True)
    created_by = models.ForeignKey(settings.AUTH_USER_MODEL, null=True, blank=True, on_delete=models.PROTECT)

    history = HistoricalRecords(table_name="calibration_historicalcalibratorconfiguration")

    class Meta:
        db_table = "calibration_calibratorconfiguration"  # its table since before the move (issue #32)
        ordering = ["calibrator", "-created_at"]
        get_latest_by = "created_at"
        constraints = [models.CheckConstraint(
            condition=models.Q(calibration_due__isnull=True) | models.Q(calibrated_on__isnull=True)
            | models.Q(calibration_due__gte=models.F("calibrated_on")), name="configuration_due_after_calibration")]

    def __str__(self):
        return f"{self.calibrator.name}: {self.file_name} ({self.created_at:%Y-%m-%d %H:%M})"


class Equipment(models.Model):
    """A measuring instrument of the laboratory besides the calibrator (ISO/IEC 17025 6.4): the comparator
    that measures the plates, the thermometer that gives the calibration's temperature. Its calibration
    certificates are kept as received; the one in force on a calibration's date is the one that counts."""

    class Kind(models.TextChoices):
        COMPARATOR = "comparator", "Comparator"
        THERMOMETER = "thermometer", "Thermometer"

    kind = models.CharField(max_length=20, choices=Kind.choices)
    name = models.CharField(max_length=200)
    serial = models.CharField(max_length=100)
    location = models.CharField(max_length=200, blank=True)
    created_at = models.DateTimeField(auto_now_add=True)

    history = HistoricalRecords(table_name="calibration_historicalequipment")

    class Meta:
        db_table = "calibration_equipment"  # its table since before the move (issue #32)
        ordering = ["kind", "name", "serial"]
        verbose_name_plural = "equipment"
        constraints = [models.UniqueConstraint(fields=["kind", "serial"], name="equipment_unique_serial")]

    def __str__(self):
        return f"{self.name} s/n {self.serial}"

    def get_absolute_url(self):
        return reverse("calibration:equipment-item", args=[self.pk])


class EquipmentCertificate(ReceivedFile):
    """The calibration certificate of a comparator or thermometer, the file as received, with what it states:
    who issued it, its number, the dates, the traceability, and (a comparator's) the standard uncertainties
    the calibration adjustment takes from it. A new calibration is a new certificate; both stay."""

    equipment = models.ForeignKey(Equipment, on_delete=models.PROTECT, related_name="certificates")
    issuer = models.CharField(max_length=200, help_text="The laboratory that calibrated it")
    number = models.CharField(max_length=100, help_text="The certificate's number")
    calibrated_on = models.DateField()
    calibration_due = models.DateField()
    traceability = models.TextField(help_text="To what national standards its values are traceable, and how")
    repeatability_mm = models.FloatField(null=True, blank=True, validators=bounded("u_r_mm"),
                                         help_text="A comparator's: standard uncertainty of one measured r (mm)")
    scale_ppm = models.FloatField(null=True, blank=True, validators=bounded("scale_ppm"),
                                  help_text="A comparator's: standard uncertainty of its scale (ppm)")
    flatness_mm = models.FloatField(null=True, blank=True, validators=bounded("flatness_mm"),
                                    help_text="A comparator's: standard uncertainty of its stage's flatness, "
                                              "per plate (mm)")
    created_at = models.DateTimeField(auto_now_add=True)
    created_by = models.ForeignKey(settings.AUTH_USER_MODEL, null=True, blank=True, on_delete=models.PROTECT)

    history = HistoricalRecords(table_name="calibration_historicalequipmentcertificate")

    class Meta:
        db_table = "calibration_equipmentcertificate"  # its table since before the move (issue #32)
        ordering = ["equipment", "-calibrated_on", "-id"]
        constraints = [
            models.UniqueConstraint(fields=["equipment", "number"], name="equipment_certificate_unique_number"),
            models.CheckConstraint(condition=Q(calibration_due__gte=models.F("calibrated_on")),
                                   name="equipment_due_after_calibration"),
        ]

    def __str__(self):
        return f"{self.issuer} certificate {self.number} ({self.calibrated_on:%Y-%m-%d})"

    def clean(self):
        if self.calibrated_on and self.calibration_due and self.calibration_due < self.calibrated_on:
            raise ValidationError({"calibration_due": "The due date is before the calibration date."})
        if self.equipment_id and self.equipment.kind != Equipment.Kind.COMPARATOR:
            given = [name for name in ("repeatability_mm", "scale_ppm", "flatness_mm")
                     if getattr(self, name) is not None]
            if given:
                raise ValidationError({given[0]: "Only a comparator's certificate states this."})


class Collimator(models.Model):
    """One row of a configuration's calibrator file, parsed."""

    configuration = models.ForeignKey(CalibratorConfiguration, on_delete=models.CASCADE, related_name="collimators")
    bank = models.CharField(max_length=10)
    azimuth_deg = models.FloatField()
    beta_nominal_deg = models.FloatField()
    beta_deg = models.FloatField()

    history = HistoricalRecords(table_name="calibration_historicalcollimator")

    class Meta:
        db_table = "calibration_collimator"  # its table since before the move (issue #32)
        ordering = ["configuration", "id"]
        constraints = [
            models.UniqueConstraint(
                fields=["configuration", "bank", "beta_nominal_deg"], name="collimator_unique_per_configuration"
            ),
        ]

    def __str__(self):
        return f"{self.bank} {self.beta_nominal_deg:g} deg"


