"""A per-username slow-down beside django-axes' per-(username, address) lockout.

Axes locks one username from one address after ``AXES_FAILURE_LIMIT`` failures.
An attacker with many addresses could still guess one password from all of
them; once a username's failures from all addresses within the cool-off reach
``AXES_USERNAME_FAILURE_LIMIT``, an attempt from an address the account has
never logged in from waits: 1 s after the newest failure, then twice as long
after each further one (at most the cool-off). The right password still works
from an address the account has used, after the wait from any other, and in a
signed-in session's signing form (which only its own failures lock): an
outsider can slow a signatory down, not lock them out.
"""

import datetime
import math

from axes.models import AccessAttempt, AccessLog
from django.conf import settings
from django.core.exceptions import PermissionDenied
from django.db import transaction
from django.db.models import F, Max, Sum
from django.utils import timezone

from accounts.models import RateWindow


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


def username_failures(username: str) -> tuple[int, datetime.datetime | None]:
    """The username's failed logins from every address within the cool-off, and when the newest was."""
    since = timezone.now() - settings.AXES_COOLOFF_TIME_DELTA
    found = AccessAttempt.objects.filter(username=username, attempt_time__gte=since).aggregate(
        total=Sum("failures_since_start"), newest=Max("attempt_time"))
    return found["total"] or 0, found["newest"]


def username_wait(username: str, address: str) -> float:
    """Seconds before ``username`` may try again from ``address`` (0: now)."""
    limit = settings.AXES_USERNAME_FAILURE_LIMIT
    failures, newest = username_failures(username)
    if failures < limit or newest is None:
        return 0.0
    if address and AccessLog.objects.filter(username=username, ip_address=address).exists():
        return 0.0  # an address the account has logged in from: only its own pair's lockout applies
    delay = min(2.0 ** min(failures - limit, 30), settings.AXES_COOLOFF_TIME * 3600)
    return max(0.0, (newest - timezone.now()).total_seconds() + delay)


class UsernameThrottleBackend:
    """Checked before the password: PermissionDenied stops Django's authentication there. The signing form
    (``purpose="signing"``) is a signed-in session's and is never slowed by failures elsewhere. No get_user:
    sessions are never this backend's (Django then asks the next one)."""

    def authenticate(self, request, username=None, password=None, purpose=None, **kwargs):
        if not username or purpose == "signing":
            return None
        from common.clients import client_address

        wait = username_wait(str(username), client_address(request) if request is not None else "")
        if wait > 0:
            if request is not None:
                request.username_wait = wait  # the login form, and the API's token endpoint, say so
            window = int(settings.AXES_COOLOFF_TIME * 3600)
            if count_hit(f"username-slowed:{str(username)[:100]}", window) == 1:  # the first refusal: one event
                from common import events
                from common.events import EventKind

                events.record(EventKind.LOCKOUT, username=str(username)[:150], data={
                    "scope": "username, from addresses it has not used",
                    "failures": username_failures(str(username))[0], "wait_s": round(wait, 1)})
            raise PermissionDenied("too many failed logins for this username")
        return None


def forget_refused_attempt(request, username: str) -> None:
    """A login refused because it came within its wait was no guess (the password was never checked), but
    Django reports it as a failed login, which axes counts: the count is taken back, so that waiting, not
    trying, is what the wait costs, and a person retrying at a new address is not locked out for it."""
    from common.clients import client_address

    newest = (AccessAttempt.objects.filter(username=username, ip_address=client_address(request),
                                           failures_since_start__gt=0).order_by("-attempt_time", "-id").first())
    if newest is not None:  # the one row axes just counted it in (one per user agent): one failure back, no more
        AccessAttempt.objects.filter(pk=newest.pk).update(failures_since_start=F("failures_since_start") - 1)


def remember_address(username: str, address: str) -> None:
    """A login by the API's token endpoint, which axes does not log as it logs a page's: the address becomes
    one the account has used, so a script at its usual address is not slowed by failures elsewhere."""
    if address:
        AccessLog.objects.create(username=username, ip_address=address, user_agent="api-token", http_accept="",
                                 path_info="/api/v1/token/")


USERNAME_SLOWED = ("After {limit} failed logins to this account from several addresses, logins from an address it "
                   "has not used before wait: try again in {seconds} s, or from an address you have logged in "
                   "from. Ask the laboratory's administrator if you did not make them.")


def username_wait_message(wait: float) -> str:
    return USERNAME_SLOWED.format(limit=settings.AXES_USERNAME_FAILURE_LIMIT, seconds=max(1, math.ceil(wait)))
