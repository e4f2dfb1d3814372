"""Certificates and their workflow.

An issued certificate's PDF bytes never change. A correction is an amendment:
a new revision under the same number that points to the one it supersedes.
"""

import uuid

from django.conf import settings
from django.db import models
from django.db.models import Q
from django.urls import reverse
from simple_history.models import HistoricalRecords

from calibration.models import Calibration, CertifiedEvaluation, Customer, Reduction
from common import storage
from common.files import StoredFile


class CertificateCounter(models.Model):
    """The last certificate number of a year; locked while a number is drawn,
    so numbers never repeat and leave no gaps."""

    year = models.PositiveIntegerField(primary_key=True)
    last = models.PositiveIntegerField(default=0)

    history = HistoricalRecords()

    def __str__(self):
        return f"{self.year}: {self.last}"


class Certificate(StoredFile):
    """One revision of a certificate: revision 0 is the original, 1, 2, ... amendments."""

    number = models.CharField(max_length=20, help_text="CAL-YYYY-NNNN")
    revision = models.PositiveIntegerField(default=0)
    calibration = models.ForeignKey(Calibration, on_delete=models.PROTECT, related_name="certificates")
    amends = models.OneToOneField("self", null=True, blank=True, on_delete=models.PROTECT,
                                  related_name="amended_by")
    reason = models.TextField(blank=True, help_text="For an amendment: why, and what changed")
    reductions = models.ManyToManyField(Reduction, related_name="certificates")
    # The calibration adjustment whose figures the certificate states (None on certificates
    # issued before the adjustment existed: they stated the mean of the plates' reductions).
    certified = models.ForeignKey(CertifiedEvaluation, null=True, blank=True, on_delete=models.PROTECT,
                                  related_name="certificates")
    # What the certificate states about the world, as it was at issue: verification, the portal
    # and the API read these, never the live customer, camera and calibrator records.
    customer = models.ForeignKey(Customer, on_delete=models.PROTECT, related_name="certificates",
                                 help_text="The customer the certificate was issued to")
    snapshot = models.JSONField(default=dict, help_text="Customer, camera, calibrator and configuration at issue")
    # The unpredictable part of the verification link printed on the certificate (and in its
    # QR code): the verification page shows what the certificate states only with it.
    verification_key = models.CharField(max_length=32, default="", editable=False)
    sha256 = models.CharField(max_length=64, unique=True)  # one PDF, one certificate revision
    # its Digital Calibration Certificate as issued: signed, and attached inside the PDF (reports/signing.py);
    # empty for revisions issued before the DCC was kept
    dcc_stored_as = models.CharField(max_length=200, blank=True, editable=False)
    dcc_sha256 = models.CharField(max_length=64, blank=True, db_index=True)
    # The DCC's uniqueIdentifier (urn:uuid:..., reports/dcc.py), one per revision, never reused. Revisions issued
    # before it was kept got one by migration 0014 while their stored DCC keeps the "CAL-YYYY-NNNN-revN" it states.
    dcc_uuid = models.UUIDField(default=uuid.uuid4, unique=True, editable=False)
    issued_at = models.DateTimeField()
    signatory = models.ForeignKey(settings.AUTH_USER_MODEL, on_delete=models.PROTECT, related_name="+")
    signatory_role = models.CharField(max_length=100)
    superseded_at = models.DateTimeField(null=True, blank=True)

    history = HistoricalRecords()

    class Meta:
        ordering = ["number", "revision"]
        constraints = [
            models.UniqueConstraint(fields=["number", "revision"], name="certificate_unique_revision"),
            models.UniqueConstraint(fields=["number"], condition=Q(superseded_at__isnull=True),
                                    name="certificate_one_current_revision"),
            # An issued calibration is issued once: a correction supersedes its current revision first.
            models.UniqueConstraint(fields=["calibration"], condition=Q(superseded_at__isnull=True),
                                    name="one_current_certificate_per_calibration"),
        ]

    def __str__(self):
        return self.number if self.revision == 0 else f"{self.number} amendment {self.revision}"

    def get_absolute_url(self):
        return reverse("reports:verify", args=[self.number])

    @property
    def pdf(self) -> bytes:
        """The PDF's bytes as issued, checked against its SHA-256 (read from the storage)."""
        return self.content

    @property
    def dcc(self) -> bytes | None:
        """The DCC's bytes as issued, checked against its SHA-256; None for a revision issued before it was kept."""
        return storage.read(self.dcc_stored_as, self.dcc_sha256) if self.dcc_stored_as else None

    @property
    def is_current(self) -> bool:
        return self.superseded_at is None


class WorkflowEvent(models.Model):
    """Who moved a calibration along its workflow, when, and with what comment."""

    class Kind(models.TextChoices):
        SUBMITTED = "submitted", "Submitted for review"
        ACCEPTED = "accepted", "Accepted in review"
        RETURNED = "returned", "Sent back"
        ISSUED = "issued", "Certificate issued"
        AMENDED = "amended", "Certificate amended"
        DECIDED = "decided", "Model check decided"
        DECISION_REQUESTED = "decision_requested", "Decision on the model check asked of a reviewer"
        REVISION = "revision", "Revision opened to correct the certificate"

    calibration = models.ForeignKey(Calibration, on_delete=models.PROTECT, related_name="workflow_events")
    kind = models.CharField(max_length=20, choices=Kind)
    user = models.ForeignKey(settings.AUTH_USER_MODEL, on_delete=models.PROTECT, related_name="+")
    comment = models.TextField(blank=True)
    created_at = models.DateTimeField(auto_now_add=True)
    # an acceptance's: the inputs key of the certified evaluation the reviewer accepted (what is issued must be it)
    evaluation_key = models.CharField(max_length=64, blank=True)

    history = HistoricalRecords()

    class Meta:
        ordering = ["calibration", "created_at", "id"]

    def __str__(self):
        return f"{self.get_kind_display()} by {self.user} at {self.created_at:%Y-%m-%d %H:%M}"


class CustomerMembership(models.Model):
    """A customer's user account: it sees that customer's cameras and issued certificates only."""

    user = models.OneToOneField(settings.AUTH_USER_MODEL, on_delete=models.CASCADE, related_name="membership")
    customer = models.ForeignKey(Customer, on_delete=models.PROTECT, related_name="members")
    invited_by = models.ForeignKey(settings.AUTH_USER_MODEL, null=True, blank=True, on_delete=models.PROTECT,
                                   related_name="+")
    created_at = models.DateTimeField(auto_now_add=True)

    history = HistoricalRecords()

    def __str__(self):
        return f"{self.user} of {self.customer}"


class UncertaintyEvaluation(models.Model):
    """The Monte Carlo evaluation of a reduction's uncertainty, kept with its inputs: the records of
    certificates issued before the calibration adjustment (nothing writes it any more; the rows stay).

    ``result`` holds the standard uncertainties of the key figures."""

    reduction = models.ForeignKey(Reduction, on_delete=models.PROTECT, related_name="uncertainties")
    u_r_mm = models.FloatField(help_text="Standard uncertainty of a measured r")
    u_beta_deg = models.FloatField(help_text="Standard uncertainty of a calibrated collimator angle")
    draws = models.PositiveIntegerField()
    seed = models.PositiveIntegerField()
    result = models.JSONField()
    created_at = models.DateTimeField(auto_now_add=True)

    history = HistoricalRecords()

    class Meta:
        constraints = [
            models.UniqueConstraint(fields=["reduction", "u_r_mm", "u_beta_deg", "draws", "seed"],
                                    name="uncertainty_unique_inputs"),
        ]

    def __str__(self):
        return f"Uncertainty of {self.reduction}"
