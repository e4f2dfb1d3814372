"""The laboratory's records.

Uploaded files are kept as received (their bytes and SHA-256) and never
edited: a correction is a new record that supersedes the old one, and both
stay. A reduction stores the result document of the numerical core together
with the inputs and parameters it used, so that what a page shows today it
shows next year.
"""

import datetime
import re
from decimal import Decimal

from django.conf import settings
from django.contrib.auth import get_user_model
from django.core.exceptions import ValidationError
from django.core.validators import MaxValueValidator, MinValueValidator
from django.db import models
from django.db.models import Q
from django.urls import reverse
from django.utils import timezone
from simple_history import register
from simple_history.models import HistoricalRecords

from calibration import reduction as core
from common.countries import validate_country_code
from common.files import ReceivedFile
from equipment.models import CalibratorConfiguration, Equipment, bounded


class Customer(models.Model):
    name = models.CharField(max_length=200, unique=True)
    address = models.TextField(blank=True, help_text="As printed on the certificate")
    # the address in its parts, where they are known (the DCC states them beside the address as printed)
    street = models.CharField(max_length=200, blank=True, help_text="Street and number")
    post_code = models.CharField(max_length=20, blank=True)
    city = models.CharField(max_length=100, blank=True)
    country = models.CharField(max_length=2, blank=True, validators=[validate_country_code],
                               help_text="ISO 3166-1 alpha-2 code, e.g. DE")
    contact = models.CharField(max_length=200, blank=True)

    history = HistoricalRecords()

    class Meta:
        ordering = ["name"]

    def __str__(self):
        return self.name

    def get_absolute_url(self):
        return reverse("calibration:customer", args=[self.pk])


# A camera's format as a certificate states it: width x height in mm, each side 10 to 500 mm.
CAMERA_FORMAT = re.compile(r"^\s*(\d+(?:\.\d+)?)\s*[x×]\s*(\d+(?:\.\d+)?)\s*mm\s*$", re.IGNORECASE)
FORMAT_SIDE_MM = (10.0, 500.0)


def validate_camera_format(text: str) -> None:
    match = CAMERA_FORMAT.match(text or "")
    if match is None:
        raise ValidationError("State the format as width x height in mm, e.g. 230 x 230 mm.")
    low, high = FORMAT_SIDE_MM
    if not all(low <= float(side) <= high for side in match.groups()):
        raise ValidationError(f"Each side of the format is {low:g} to {high:g} mm; {text.strip()} is not a camera's.")


def dated(text: str) -> bool:
    """Whether ``text`` names a real date as YYYY-MM-DD."""
    for found in re.findall(r"\b(\d{4}-\d{2}-\d{2})\b", text):
        try:
            datetime.date.fromisoformat(found)
        except ValueError:
            continue
        return True
    return False


def validate_dated_evidence(text: str) -> None:
    """Evidence for a stated uncertainty names its date (YYYY-MM-DD, a real one)."""
    if text.strip() and not dated(text):
        raise ValidationError("Give the evidence's date as YYYY-MM-DD, e.g. “platen certificate PF-12 of 2026-03-02”.")


class Camera(models.Model):
    customer = models.ForeignKey(Customer, on_delete=models.PROTECT, related_name="cameras")
    make = models.CharField(max_length=100)
    model = models.CharField(max_length=100)
    serial = models.CharField(max_length=100)
    lens_make = models.CharField(max_length=100, blank=True)
    lens_model = models.CharField(max_length=100, blank=True)
    lens_serial = models.CharField(max_length=100, blank=True)
    nominal_focal_length_mm = models.DecimalField(
        max_digits=7, decimal_places=3, validators=[MinValueValidator(Decimal("0.001"), "A focal length is positive.")]
    )
    format = models.CharField(max_length=50, blank=True, validators=[validate_camera_format],
                              help_text="width x height in mm, e.g. 230 x 230 mm")
    platen_flatness_mm = models.FloatField(
        null=True, blank=True, validators=bounded("platen_flatness_mm"),
        help_text="Standard uncertainty of the platen's flatness as recorded for this camera (mm): one dome "
                  "common to every plate of its calibrations. Empty: the laboratory's LAB_PLATEN_FLATNESS_MM.")
    platen_flatness_evidence = models.CharField(
        max_length=300, blank=True, validators=[validate_dated_evidence],
        help_text="Where the platen flatness comes from: a certificate, a study or a document, with its date "
                  "(YYYY-MM-DD)")

    history = HistoricalRecords()

    class Meta:
        ordering = ["make", "model", "serial"]
        constraints = [
            models.UniqueConstraint(fields=["make", "model", "serial"], name="camera_unique_serial"),
            models.CheckConstraint(condition=Q(nominal_focal_length_mm__gt=0), name="camera_focal_length_positive"),
        ]

    def __str__(self):
        return f"{self.make} {self.model} s/n {self.serial}"

    def get_absolute_url(self):
        return reverse("calibration:camera", args=[self.pk])


class Calibration(models.Model):
    """A calibration job: one camera on one calibrator configuration."""

    class Status(models.TextChoices):
        IN_PROGRESS = "in_progress", "In progress"
        SUBMITTED = "submitted", "Submitted for review"
        ACCEPTED = "accepted", "Accepted"
        ISSUED = "issued", "Issued"

    camera = models.ForeignKey(Camera, on_delete=models.PROTECT, related_name="calibrations")
    configuration = models.ForeignKey(CalibratorConfiguration, on_delete=models.PROTECT, related_name="calibrations")
    received_on = models.DateField(null=True, blank=True)
    calibrated_on = models.DateField(null=True, blank=True)
    technician = models.ForeignKey(settings.AUTH_USER_MODEL, null=True, blank=True, on_delete=models.PROTECT)
    temperature_c = models.FloatField(null=True, blank=True,
                                      validators=[MinValueValidator(-40.0), MaxValueValidator(60.0)],
                                      help_text="The laboratory's temperature, -40 to 60 °C")
    notes = models.TextField(blank=True)
    # One set of parameters for the certified figures of all plates (each plate's
    # Washer tables keep the parameters of their own reduction).
    cfl_criterion = models.CharField(max_length=20, choices=list(core.CFL_CRITERION_LABELS.items()),
                                     default=core.DEFAULT_CFL_CRITERION, verbose_name="CFL criterion")
    fit_min_deg = models.FloatField(default=core.DEFAULT_FIT_MIN_DEG,
                                    validators=[MinValueValidator(0.0), MaxValueValidator(core.MAX_FIT_MIN_DEG)],
                                    verbose_name="Fit angles from (°)",
                                    help_text="Part 1's tipping fit, the adjustment's starting values")
    status = models.CharField(max_length=20, choices=Status, default=Status.IN_PROGRESS)
    created_at = models.DateTimeField(auto_now_add=True)
    # The conditions of the calibration, printed under "Conditions" (an empty one is left out).
    resolving_power = models.JSONField(default=list, blank=True, help_text=(
        "Resolving power read at each field angle: [{beta_deg, radial_lpmm, tangential_lpmm}], ascending"))
    filter_name = models.CharField(max_length=100, blank=True, verbose_name="Filter")
    filter_wedge_arcsec = models.FloatField(null=True, blank=True, validators=[MinValueValidator(0.0)],
                                            verbose_name="Filter wedge (″)")
    magazine = models.CharField(max_length=100, blank=True)
    platen_flatness_um = models.FloatField(null=True, blank=True, validators=[MinValueValidator(0.0)],
                                           verbose_name="Platen flatness (µm)")
    shutter = models.CharField(max_length=100, blank=True)
    aperture = models.CharField(max_length=50, blank=True, help_text="e.g. f/5.6")
    light_source = models.CharField(max_length=100, blank=True)
    # A revision: the draft copy of an issued calibration that an amendment corrects (ISO/IEC 17025 7.8.8).
    # Its certificate is the next revision of the number the revised calibration's current one carries.
    comparator = models.ForeignKey(Equipment, null=True, blank=True, on_delete=models.PROTECT, related_name="+",
                                   limit_choices_to={"kind": Equipment.Kind.COMPARATOR},
                                   help_text="The comparator that measured the plates")
    thermometer = models.ForeignKey(Equipment, null=True, blank=True, on_delete=models.PROTECT, related_name="+",
                                    limit_choices_to={"kind": Equipment.Kind.THERMOMETER},
                                    help_text="The thermometer that gave the temperature")
    revises = models.ForeignKey("self", null=True, blank=True, on_delete=models.PROTECT, related_name="revisions",
                                help_text="The issued calibration this one corrects")
    amendment_reason = models.TextField(blank=True, help_text="For a revision: why the certificate is amended")

    history = HistoricalRecords()

    class Meta:
        ordering = ["-created_at"]
        constraints = [models.CheckConstraint(condition=Q(revises__isnull=True) | ~Q(amendment_reason=""),
                                              name="revision_states_its_reason")]
        indexes = [
            models.Index(fields=["created_at", "id"], name="calibration_created"),
            models.Index(fields=["status", "created_at"], name="calibration_status_created"),
            models.Index(fields=["calibrated_on"], name="calibration_calibrated_on"),
        ]

    def __str__(self):
        return f"Calibration {self.pk} of {self.camera}"

    def clean(self):
        # The one place of this rule: the page's form and the API's serializer both call it.
        latest = timezone.localdate() + datetime.timedelta(days=1)  # a day's grace for a lab east of UTC
        for name in ("received_on", "calibrated_on"):  # first: a date to come is the error, not their order
            day = getattr(self, name)
            if day and day > latest:
                raise ValidationError({name: f"{day:%Y-%m-%d} is in the future: a date the camera was received "
                                             "or calibrated on has passed."})
        if self.received_on and self.calibrated_on and self.calibrated_on < self.received_on:
            raise ValidationError({"calibrated_on": "The calibration date is before the date the camera was received."})
        self._check_equipment()
        try:
            readings = self.resolving_power_readings()
            core.check_readings(readings)  # the core's rule on the angles and the readings
        except (TypeError, KeyError, ValueError, OverflowError) as error:
            message = f"missing {error}" if isinstance(error, KeyError) else str(error)
            raise ValidationError({"resolving_power": f"Resolving power: {message}."}) from None
        # stored as the three numbers of each reading, nothing else
        self.resolving_power = [{"beta_deg": r.beta_deg, "radial_lpmm": r.radial_lpmm,
                                 "tangential_lpmm": r.tangential_lpmm} for r in readings]

    def _check_equipment(self):
        for name, kind in (("comparator", Equipment.Kind.COMPARATOR), ("thermometer", Equipment.Kind.THERMOMETER)):
            item = getattr(self, name)
            if item is not None and item.kind != kind:
                raise ValidationError({name: f"{item} is a {item.get_kind_display().lower()}, not a "
                                             f"{kind.label.lower()}."})

    def resolving_power_readings(self) -> list:
        """The resolving power as the core's readings (empty when none was entered)."""
        rows = self.resolving_power or []
        if not isinstance(rows, list):
            raise TypeError("a list of readings [{beta_deg, radial_lpmm, tangential_lpmm}] is expected")
        return [core.Reading(float(row["beta_deg"]), float(row["radial_lpmm"]), float(row["tangential_lpmm"]))
                for row in rows]

    @property
    def is_editable(self) -> bool:
        """Its plates and records may change: it has not left the technician's hands (the one rule)."""
        return self.status == self.Status.IN_PROGRESS

    def get_absolute_url(self):
        return reverse("calibration:calibration", args=[self.pk])


# What a revision copies of the calibration it corrects: its conditions and parameters (not its status).
REVISION_FIELDS = ("camera", "configuration", "comparator", "thermometer", "received_on", "calibrated_on",
                   "temperature_c", "notes",
                   "cfl_criterion", "fit_min_deg", "resolving_power", "filter_name", "filter_wedge_arcsec",
                   "magazine", "platen_flatness_um", "shutter", "aperture", "light_source")


class Specification(models.Model):
    """A customer's specification for a calibration (ISO/IEC 17025 7.8.6): the limits the camera is to meet
    and the decision rule agreed with the customer (ILAC-G8:09/2019). Each limit left empty is not judged;
    with no specification, a certificate states no conformity."""

    class Rule(models.TextChoices):
        SIMPLE = "simple", "Simple acceptance (w = 0)"
        GUARDED = "guarded", "Guarded acceptance (w = U)"

    calibration = models.OneToOneField(Calibration, on_delete=models.PROTECT, related_name="specification")
    rule = models.CharField(max_length=20, choices=Rule.choices, verbose_name="Decision rule")
    agreed_with = models.CharField(max_length=200, help_text="Who at the customer agreed the rule, and where "
                                                             "(e.g. the order's number)")
    cfl_min_mm = models.FloatField(null=True, blank=True, validators=[MinValueValidator(0.001)],
                                   verbose_name="CFL at least (mm)")
    cfl_max_mm = models.FloatField(null=True, blank=True, validators=[MinValueValidator(0.001)],
                                   verbose_name="CFL at most (mm)")
    distortion_max_um = models.FloatField(null=True, blank=True, validators=[MinValueValidator(0.0)],
                                          verbose_name="Largest |distortion| at most (µm)")
    ppa_offset_max_mm = models.FloatField(null=True, blank=True, validators=[MinValueValidator(0.0)],
                                          verbose_name="PPA from the fiducial centre at most (mm)")
    resolving_power_min_lpmm = models.FloatField(null=True, blank=True, validators=[MinValueValidator(0.0)],
                                                 verbose_name="AWAR at least (lines/mm)")
    created_at = models.DateTimeField(auto_now_add=True)
    created_by = models.ForeignKey(settings.AUTH_USER_MODEL, null=True, blank=True, on_delete=models.PROTECT,
                                   related_name="+")

    history = HistoricalRecords()

    LIMITS = ("cfl_min_mm", "cfl_max_mm", "distortion_max_um", "ppa_offset_max_mm", "resolving_power_min_lpmm")

    class Meta:
        constraints = [models.CheckConstraint(
            condition=(Q(cfl_min_mm__isnull=True) | Q(cfl_max_mm__isnull=True)
                       | Q(cfl_max_mm__gte=models.F("cfl_min_mm"))), name="specification_cfl_range")]

    def __str__(self):
        return f"Specification of {self.calibration} ({self.get_rule_display()})"

    def get_absolute_url(self):
        return self.calibration.get_absolute_url()

    def clean(self):
        if self.cfl_min_mm is not None and self.cfl_max_mm is not None and self.cfl_max_mm < self.cfl_min_mm:
            raise ValidationError({"cfl_max_mm": "The upper limit of the CFL is below its lower limit."})
        if all(getattr(self, name) is None for name in self.LIMITS):
            raise ValidationError("A specification states at least one limit.")


class Plate(models.Model):
    """One exposure of the camera on the calibrator (1A, 2B, ...)."""

    calibration = models.ForeignKey(Calibration, on_delete=models.PROTECT, related_name="plates")
    label = models.CharField(max_length=20)
    orientation_deg = models.FloatField(default=0.0, help_text="Rotation of the camera about its axis")
    notes = models.TextField(blank=True)
    created_at = models.DateTimeField(auto_now_add=True)

    history = HistoricalRecords()

    class Meta:
        ordering = ["calibration", "label"]
        constraints = [
            models.UniqueConstraint(fields=["calibration", "label"], name="plate_unique_label"),
        ]

    def __str__(self):
        return f"Plate {self.label}"

    def get_absolute_url(self):
        return reverse("calibration:plate", args=[self.pk])


class PlateFile(ReceivedFile):
    """A file of a plate as uploaded: who and when, and the earlier file it supersedes (both stay)."""

    uploaded_at = models.DateTimeField(auto_now_add=True)
    uploaded_by = models.ForeignKey(settings.AUTH_USER_MODEL, null=True, blank=True, on_delete=models.PROTECT)
    supersedes = models.OneToOneField(
        "self", null=True, blank=True, on_delete=models.PROTECT, related_name="superseded_by"
    )
    superseded_at = models.DateTimeField(null=True, blank=True)

    class Meta:
        abstract = True


class RTable(PlateFile):
    """One uploaded r-table of one diameter of a plate, exactly as received.

    Never edited. A new upload for the same diameter supersedes the active
    one (``supersedes`` points back to it and it gets ``superseded_at``);
    both stay, and at most one per plate and diameter is active.
    """

    plate = models.ForeignKey(Plate, on_delete=models.PROTECT, related_name="rtables")
    diameter = models.CharField(max_length=21, help_text="The banks, first side first, e.g. I-II")

    history = HistoricalRecords()

    class Meta:
        ordering = ["plate", "diameter", "uploaded_at", "id"]
        constraints = [
            models.UniqueConstraint(
                fields=["plate", "diameter"],
                condition=Q(superseded_at__isnull=True),
                name="rtable_one_active_per_diameter",
            ),
        ]

    def __str__(self):
        return f"{self.file_name} ({self.diameter})"


class FiducialFile(PlateFile):
    """The fiducial file of a plate (``point,x_mm,y_mm``): the comparator coordinates of its fiducial
    marks and central image, exactly as received. Never edited; a new upload supersedes the active one,
    as for r-tables, and both stay."""

    plate = models.ForeignKey(Plate, on_delete=models.PROTECT, related_name="fiducial_files")

    history = HistoricalRecords()

    class Meta:
        ordering = ["plate", "uploaded_at", "id"]
        constraints = [
            models.UniqueConstraint(fields=["plate"], condition=Q(superseded_at__isnull=True),
                                    name="fiducial_file_one_active_per_plate"),
        ]

    def __str__(self):
        return f"{self.file_name} (fiducials)"


class Measurement(models.Model):
    """One r of an r-table, parsed from its file (the file stays the record)."""

    rtable = models.ForeignKey(RTable, on_delete=models.CASCADE, related_name="measurements")
    bank = models.CharField(max_length=10)
    beta_nominal_deg = models.FloatField()
    r_mm = models.FloatField()
    line = models.PositiveIntegerField()

    history = HistoricalRecords()

    class Meta:
        ordering = ["rtable", "line", "bank"]
        constraints = [
            models.UniqueConstraint(fields=["rtable", "bank", "beta_nominal_deg"], name="measurement_unique"),
            models.CheckConstraint(condition=Q(r_mm__gt=0), name="measurement_r_positive"),
        ]

    def __str__(self):
        return f"{self.bank} {self.beta_nominal_deg:g}: {self.r_mm} mm"


class Reduction(models.Model):
    """The result of ``reduce_plate`` for a plate, with what it was made from.

    Re-reducing adds a Reduction; the latest is the plate's current one.
    """

    Criterion = models.TextChoices("Criterion", [(name.upper().replace("-", "_"), (name, label))
                                                  for name, label in core.CFL_CRITERION_LABELS.items()])

    plate = models.ForeignKey(Plate, on_delete=models.PROTECT, related_name="reductions")
    configuration = models.ForeignKey(CalibratorConfiguration, on_delete=models.PROTECT, related_name="reductions")
    rtables = models.ManyToManyField(RTable, related_name="reductions")
    orientation_deg = models.FloatField()
    fit_min_deg = models.FloatField()
    cfl_criterion = models.CharField(max_length=20, choices=Criterion)
    reducer_version = models.CharField(max_length=20)
    result = models.JSONField()
    # Key figures of ``result``, as columns so that lists need not read the document.
    efl_mm = models.FloatField()
    cfl_mm = models.FloatField()
    epsilon_deg = models.FloatField()
    point_of_symmetry_x_mm = models.FloatField()
    point_of_symmetry_y_mm = models.FloatField()
    created_at = models.DateTimeField(auto_now_add=True)
    created_by = models.ForeignKey(settings.AUTH_USER_MODEL, null=True, blank=True, on_delete=models.PROTECT)

    history = HistoricalRecords(excluded_fields=['result'])

    class Meta:
        ordering = ["plate", "-created_at", "-id"]
        get_latest_by = ["created_at", "id"]
        constraints = [
            models.CheckConstraint(
                condition=Q(efl_mm__gt=0) & Q(cfl_mm__gt=0), name="reduction_focal_lengths_positive"
            ),
        ]

    def __str__(self):
        return f"Reduction {self.pk} of {self.plate}"

    def get_absolute_url(self):
        return reverse("calibration:plate", args=[self.plate_id]) + f"?reduction={self.pk}"


# Accounts and their roles (groups) keep a history too: who was given which
# role, and when. Passwords and login times are left out of it. (Registered here since before the accounts
# app: the history of its roles is a table named by the app.)
register(
    get_user_model(), app="calibration", table_name="calibration_historical_user",
    excluded_fields=["password", "last_login"], m2m_fields=["groups"],
)


class CertifiedEvaluation(models.Model):
    """The calibration adjustment of a calibration's plates (METHOD.md part 2), kept with its inputs.

    ``inputs_key`` is the SHA-256 of everything the result depends on (the
    reductions and their r-tables, the configuration, the parameters and
    uncertainties, the core's version): the same inputs are evaluated once,
    and an evaluation is never changed."""

    calibration = models.ForeignKey(Calibration, on_delete=models.PROTECT, related_name="certified_evaluations")
    inputs_key = models.CharField(max_length=64)
    inputs = models.JSONField()
    result = models.JSONField()
    created_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        ordering = ["calibration", "-created_at"]
        constraints = [
            models.UniqueConstraint(fields=["calibration", "inputs_key"], name="certified_unique_inputs"),
        ]

    def __str__(self):
        return f"Certified figures of {self.calibration}"


class ModelCheckDecision(models.Model):
    """A reviewer's decision on a failed model check of one evaluation (its ``inputs_key``): the cause they
    found and what is done. Only "issue with the Birge-scaled uncertainty" lets the calibration go on; the
    decision is printed on the certificate. New inputs (a plate remeasured, another parameter) are a new
    evaluation, which needs its own decision."""

    class Decision(models.TextChoices):
        ISSUE_SCALED = "issue_scaled", "Issue with the Birge-scaled uncertainty"
        ISSUE_KEPT = "issue_kept", "Issue with the named readings kept"
        REFIT = "refit", "Refit with another model"
        REMEASURE = "remeasure", "Remeasure"

    calibration = models.ForeignKey(Calibration, on_delete=models.PROTECT, related_name="model_check_decisions")
    inputs_key = models.CharField(max_length=64, help_text="The evaluation decided on")
    cause = models.TextField(help_text="What the residuals say: the cause the reviewer found")
    decision = models.CharField(max_length=20, choices=Decision.choices)
    decided_by = models.ForeignKey(settings.AUTH_USER_MODEL, on_delete=models.PROTECT, related_name="+")
    decided_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        ordering = ["calibration", "-decided_at", "-id"]
        constraints = [models.CheckConstraint(condition=~models.Q(cause=""), name="decision_states_its_cause")]

    def __str__(self):
        return f"{self.get_decision_display()} ({self.calibration})"
