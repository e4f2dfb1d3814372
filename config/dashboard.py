"""The staff dashboard: each role's work queue, from the abilities that decide the work (one rule).

It sits in the top layer because a queue crosses the apps: calibrations
(records), their review and certificates (reports) and the audit log.
"""

from django.contrib.auth.models import User
from django.db.models import Prefetch, Q
from django.shortcuts import render
from django.utils import timezone

from accounts import abilities as record_abilities
from accounts import services as accounts_services
from accounts.models import Authorisation
from accounts.permissions import staff_required
from accounts.roles import STAFF_ROLES
from accounts.selectors import unheld_works
from audit.models import AuditEvent
from audit.selectors import named
from calibration import selectors
from calibration.models import Calibration
from reports import abilities
from reports.models import Certificate, WorkflowEvent
from reports.selectors import open_decision_request

QUEUE_LENGTH = 20
# the queues look at this many calibrations of a state, newest first
QUEUE_WINDOW = 200


# The calibrations that were ever asked a decision on their model check: their queue looks at them alone, so
# that no number of newer calibrations pushes one out of its window.
_ASKED = Q(pk__in=WorkflowEvent.objects.filter(kind=WorkflowEvent.Kind.DECISION_REQUESTED).values("calibration"))


def _asked(*where) -> list[tuple]:
    """The calibrations in progress with an open request for a decision on their model check, each with it."""
    found = ((c, open_decision_request(c.events_newest_first))
             for c in _calibrations(Calibration.Status.IN_PROGRESS, _ASKED, *where))
    return [(c, request) for c, request in found if request is not None]


def _calibrations(status, *where):
    return (Calibration.objects.filter(*where, status=status)
            .select_related("camera__customer", "configuration__calibrator", "technician")
            .prefetch_related("plates", "certificates", Prefetch("workflow_events", queryset=WorkflowEvent.objects
                                                 .select_related("user").order_by("-created_at", "-id"),
                                                 to_attr="events_newest_first"))
            .order_by("-created_at", "-id")[:QUEUE_WINDOW])


def queues(request) -> dict:
    """What is waiting for the request's user, by the abilities of their roles (a user may hold several).
    Worked out once per request: the dashboard shows the queues, every page's navigation counts them."""
    if not hasattr(request, "_queues"):
        request._queues = _queues(request.user)
    return request._queues


def _queues(user) -> dict:
    found = {}
    if record_abilities.may(user, "calibration"):
        mine = list(_calibrations(Calibration.Status.IN_PROGRESS, Q(technician=user) | Q(technician__isnull=True)))
        sent_back = [c for c in mine if c.events_newest_first
                     and c.events_newest_first[0].kind == WorkflowEvent.Kind.RETURNED]
        found["sent_back"] = [(c, c.events_newest_first[0]) for c in sent_back]
        found["waiting_decision"] = _asked(Q(technician=user) | Q(technician__isnull=True))
        waiting = {c for c, _ in found["waiting_decision"]}
        found["in_progress"] = [c for c in mine if c not in sent_back and c not in waiting]
    if record_abilities.may(user, "review"):
        asked = _asked()
        made = abilities.contributors_of([c for c, _ in asked])
        found["to_decide"] = [(c, request) for c, request in asked
                              if abilities.decide_model_check(user, c, made[c.pk])]
        submitted = list(_calibrations(Calibration.Status.SUBMITTED))
        known = abilities.contributors_of(submitted)
        found["to_review"] = [c for c in submitted if abilities.review(user, c, known[c.pk])]
        found["not_yours_to_review"] = len(submitted) - len(found["to_review"])
    if record_abilities.may(user, "issue"):
        accepted = list(_calibrations(Calibration.Status.ACCEPTED))
        made, reviewed = abilities.contributors_of(accepted), abilities.reviewers_of(accepted)
        found["to_sign"] = [c for c in accepted if abilities.issue(user, c, made[c.pk], reviewed[c.pk])]
    if record_abilities.may(user, "accounts"):
        pending = (Authorisation.objects.filter(awaiting_confirmation=True, revoked_on__isnull=True)
                   .select_related("user", "granted_by").order_by("granted_at", "id"))
        found["to_confirm"] = [record for record in pending if not accounts_services.confirmation_refused(record, user)]
    # notices, present only when they say something: the user's own grants awaiting confirmation, work nobody holds
    if mine := list(Authorisation.objects.filter(user=user, awaiting_confirmation=True, revoked_on__isnull=True)):
        found["awaiting_mine"] = mine
    if unheld := [record_abilities.WORK_NAMES[work] for work in unheld_works()]:
        found["unheld"] = unheld
    return {key: value[:QUEUE_LENGTH] if isinstance(value, list) else value for key, value in found.items()}


def waiting_count(request) -> int:
    """Items waiting for the request's user: the count beside Dashboard in the navigation."""
    found = queues(request)
    return sum(len(found.get(key, ())) for key in ("sent_back", "to_decide", "to_review", "to_sign", "to_confirm"))


@staff_required
def dashboard(request):
    user = request.user
    context = {"queues": queues(request), "recent": selectors.calibrations_recent()}
    if record_abilities.may(user, "audit"):
        context["events"] = named(AuditEvent.objects.order_by("-created_at", "-id")[:10])
        context["issued"] = (Certificate.objects.filter(superseded_at__isnull=True)
                             .select_related("calibration__camera").order_by("-issued_at")[:10])
    if record_abilities.may(user, "calibrator"):
        context["calibrators"] = selectors.calibrators_list()
        context["falling_due"] = selectors.equipment_falling_due(timezone.localdate())
        context["due_days"] = selectors.DUE_WARNING_DAYS
        context["accounts"] = (User.objects.filter(groups__name__in=STAFF_ROLES, is_active=True).distinct()
                               .prefetch_related("groups").order_by("username"))
    return render(request, "dashboard.html", context)
