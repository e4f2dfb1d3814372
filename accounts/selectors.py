"""Reads of the staff records: who holds which work on a day, and the work nobody may do."""

from django.contrib.auth.models import User
from django.db.models import Q
from django.utils import timezone

from accounts.models import Authorisation
from accounts.roles import WORK_ROLE


def authorisation_on(user, work: str, day) -> Authorisation | None:
    """The authorisation of ``user`` for ``work`` in force on ``day`` (None when there is none)."""
    if user is None or not user.is_authenticated:
        return None
    return Authorisation.objects.filter(user=user, work=work).in_force(day).order_by("-valid_from", "-id").first()


def holders(work: str, day=None, *, open_ended: bool = False):
    """The active accounts holding the role of ``work`` and an authorisation for it in force on ``day``
    (``open_ended``: one with no last day)."""
    records = Authorisation.objects.filter(work=work).in_force(day or timezone.localdate())
    if open_ended:
        records = records.filter(valid_until__isnull=True)
    return User.objects.filter(is_active=True, groups__name=WORK_ROLE[work], pk__in=records.values("user")
                               ).distinct()


def lasting_administrators():
    """The active lab administrators whose administration is in force today with no last day: the laboratory
    keeps one whatever changes (an administration ending tomorrow would leave it none)."""
    return holders(Authorisation.Work.ADMINISTER, open_ended=True)


def unheld_works(day=None) -> list[str]:
    """The kinds of work (measure, review, sign) nobody may do on ``day``, in one query (the dashboard says so)."""
    works = (Authorisation.Work.REDUCE, Authorisation.Work.REVIEW, Authorisation.Work.SIGN)
    held_by_role = Q()
    for work in works:
        held_by_role |= Q(work=work, user__groups__name=WORK_ROLE[work])
    held = set(Authorisation.objects.in_force(day or timezone.localdate()).filter(held_by_role, user__is_active=True)
               .values_list("work", flat=True).distinct())
    return [work for work in works if work not in held]
