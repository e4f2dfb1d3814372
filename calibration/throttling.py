"""A per-username limit beside django-axes' per-(username, address) lockout.

Axes locks one username from one address after ``AXES_FAILURE_LIMIT`` failures.
An attacker with many addresses could still guess one password from all of
them; this backend refuses a username everywhere once its failures from all
addresses within the cool-off reach ``AXES_USERNAME_FAILURE_LIMIT`` (ten times
more), so guessing stops, while locking a signatory out from everywhere takes
that many failures, not five.
"""

import datetime

from axes.models import AccessAttempt
from django.conf import settings
from django.core.exceptions import PermissionDenied
from django.db import transaction
from django.db.models import F, Sum
from django.utils import timezone

from calibration.models import RateWindow


def count_hit(key: str, window_s: int) -> int:
    """Count one request under ``key`` in the current window of ``window_s`` seconds; the count so far, this
    request included. The increment is one UPDATE in the database, so N parallel requests count N."""
    now = timezone.now()
    start = int(now.timestamp() // window_s) * window_s
    window_key = f"{key}:{start}"
    expires = datetime.datetime.fromtimestamp(start + window_s, tz=datetime.UTC)
    with transaction.atomic():
        row, created = RateWindow.objects.get_or_create(key=window_key, defaults={"expires_at": expires})
        if created:  # a new window: the expired ones go
            RateWindow.objects.filter(expires_at__lt=now).delete()
        RateWindow.objects.filter(pk=row.pk).update(count=F("count") + 1)
        return RateWindow.objects.filter(pk=row.pk).values_list("count", flat=True).get()


def username_failures(username: str) -> int:
    since = timezone.now() - settings.AXES_COOLOFF_TIME_DELTA
    total = AccessAttempt.objects.filter(username=username, attempt_time__gte=since).aggregate(
        total=Sum("failures_since_start"))["total"]
    return total or 0


class UsernameThrottleBackend:
    """Checked before the password: PermissionDenied stops Django's authentication there."""

    def authenticate(self, request, username=None, password=None, **kwargs):
        if username and (failures := username_failures(username)) >= settings.AXES_USERNAME_FAILURE_LIMIT:
            if request is not None:
                request.username_locked = True  # the login form and the signing form say so
            if failures == settings.AXES_USERNAME_FAILURE_LIMIT:  # the first refusal: one audit event
                from calibration import events
                from calibration.events import EventKind

                events.record(EventKind.LOCKOUT, username=str(username)[:150], data={
                    "scope": "username, from every address", "failures": failures,
                    "minutes": settings.AXES_COOLOFF_TIME * 60})
            raise PermissionDenied("too many failed logins for this username")
        return None


USERNAME_LOCKED = ("This account is locked for {minutes:g} minutes after {limit} failed logins from several "
                   "addresses, even for the right password. Try again later, or ask the laboratory's "
                   "administrator.")


def username_locked_message() -> str:
    return USERNAME_LOCKED.format(minutes=settings.AXES_COOLOFF_TIME * 60,
                                  limit=settings.AXES_USERNAME_FAILURE_LIMIT)
    # No get_user: sessions are never this backend's (Django then asks the next one).
