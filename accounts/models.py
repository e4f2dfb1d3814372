"""The staff's records: a signatory's title, the authorisations (who may do which work, from when, confirmed by
whom), the API tokens, the request counters, and the history of the accounts and their roles. The tables keep
the names they had in the records app (issue #32)."""

from django.conf import settings
from django.db import models
from django.db.models import Q
from simple_history.models import HistoricalRecords


class StaffProfile(models.Model):
    """What a certificate says of the person who signs it besides their name: their title (function)."""

    user = models.OneToOneField(settings.AUTH_USER_MODEL, on_delete=models.PROTECT, related_name="staff_profile")
    title = models.CharField(max_length=100, blank=True, help_text="e.g. Head of the calibration laboratory")
    invited_by = models.ForeignKey(settings.AUTH_USER_MODEL, null=True, blank=True, on_delete=models.PROTECT,
                                   related_name="+", help_text="Who opened the account; empty: the command line")

    history = HistoricalRecords(table_name="calibration_historicalstaffprofile")

    class Meta:
        db_table = "calibration_staffprofile"  # its table since before the move (issue #32)

    def __str__(self):
        return f"{self.user}: {self.title}"


class AuthorisationQuerySet(models.QuerySet):
    def in_force(self, day):
        """The authorisations that hold on ``day``: confirmed, begun, not past their last day, not revoked by
        then."""
        return (self.filter(awaiting_confirmation=False, valid_from__lte=day)
                .filter(Q(valid_until__isnull=True) | Q(valid_until__gte=day))
                .filter(Q(revoked_on__isnull=True) | Q(revoked_on__gt=day)))


class Authorisation(models.Model):
    """What a person is authorised to do (ISO/IEC 17025 6.2.5, 6.2.6): one kind of work, from a date until a
    last day (or further notice), granted by a lab administrator other than themselves. A role opens the pages;
    the authorisation in force on the day is what lets a person submit, review or sign, or administer the lab's
    accounts and equipment. Four eyes: a grant holds only once a second administrator, independent of both the
    grantee and the grantor, confirms it (calibration/services.py, ``authorisation_confirm``). Revoking it
    records the day it stops (the record stays); a new period is a new authorisation."""

    class Work(models.TextChoices):
        REDUCE = "reduce", "Measure, reduce and submit"
        REVIEW = "review", "Review"
        SIGN = "sign", "Sign certificates"
        ADMINISTER = "administer", "Administer accounts and equipment"
        AUDIT = "audit", "Audit: read everything, the audit log included"

    user = models.ForeignKey(settings.AUTH_USER_MODEL, on_delete=models.PROTECT, related_name="authorisations")
    work = models.CharField(max_length=20, choices=Work.choices)
    valid_from = models.DateField()
    valid_until = models.DateField(null=True, blank=True, help_text="The last day; empty: until revoked")
    granted_by = models.ForeignKey(settings.AUTH_USER_MODEL, null=True, blank=True, on_delete=models.PROTECT,
                                   related_name="+", help_text="Empty: recorded from a role held before "
                                                               "authorisations were kept")
    granted_at = models.DateTimeField(auto_now_add=True)
    revoked_on = models.DateField(null=True, blank=True, help_text="The first day it no longer holds")
    revoked_by = models.ForeignKey(settings.AUTH_USER_MODEL, null=True, blank=True, on_delete=models.PROTECT,
                                   related_name="+")
    awaiting_confirmation = models.BooleanField(default=False, help_text="Granted, not yet confirmed: not in force")
    confirmed_by = models.ForeignKey(settings.AUTH_USER_MODEL, null=True, blank=True, on_delete=models.PROTECT,
                                     related_name="+", help_text="The second administrator (or the site's superuser)")
    confirmed_at = models.DateTimeField(null=True, blank=True)

    objects = AuthorisationQuerySet.as_manager()
    history = HistoricalRecords(table_name="calibration_historicalauthorisation")

    class Meta:
        db_table = "calibration_authorisation"  # its table since before the move (issue #32)
        ordering = ["user", "work", "-valid_from", "-id"]
        constraints = [
            models.CheckConstraint(condition=Q(valid_until__isnull=True) | Q(valid_until__gte=models.F("valid_from")),
                                   name="authorisation_until_after_from"),
            models.CheckConstraint(condition=~Q(granted_by=models.F("user")), name="authorisation_not_self_granted"),
            models.CheckConstraint(condition=~Q(confirmed_by=models.F("user"))
                                   & ~Q(confirmed_by=models.F("granted_by")),
                                   name="authorisation_confirmed_by_a_third"),
        ]

    def __str__(self):
        until = f" to {self.valid_until:%Y-%m-%d}" if self.valid_until else ""
        return f"{self.get_work_display()} from {self.valid_from:%Y-%m-%d}{until}"



class ApiToken(models.Model):
    """An API token, one per device that asked for it: only its keyed digest is stored (the key is shown once, to
    the one who logged in), so a copy of the database holds no usable token. It expires API_TOKEN_TTL_S after
    it was issued; a logout, a password change or a deactivation revokes every token of the account."""

    user = models.ForeignKey(settings.AUTH_USER_MODEL, on_delete=models.CASCADE, related_name="api_tokens")
    digest = models.CharField(max_length=64, unique=True, help_text="HMAC-SHA256 of the key under the server's secret")
    prefix = models.CharField(max_length=8, help_text="The key's first characters, to tell tokens apart")
    created_at = models.DateTimeField(auto_now_add=True)

    class Meta:
        db_table = "calibration_apitoken"  # its table since before the move (issue #32)
        ordering = ["user", "-created_at"]

    def __str__(self):
        return f"API token {self.prefix}… of {self.user}"


class RateWindow(models.Model):
    """A counter of requests in one window of time (the verify page's limit per address and minute): counted
    with an atomic UPDATE, so that parallel requests cannot pass the limit together, whatever the cache."""

    key = models.CharField(max_length=200, unique=True)
    count = models.PositiveIntegerField(default=0)
    expires_at = models.DateTimeField(db_index=True)

    class Meta:
        db_table = "calibration_ratewindow"  # its table since before the move (issue #32)

    def __str__(self):
        return f"{self.key}: {self.count}"
