"""Breadcrumbs: a record's place (customer › camera › calibration › plate, or a calibrator), led by the
list the user last came from (the dashboard, a search of the calibrations, a page of cameras), whose link
returns to it as it was, query and page included."""

from django.urls import reverse

from calibration.models import Calibration, Camera, Customer, Plate
from equipment.models import Calibrator, Equipment

# The lists a trail may start from, by URL name, with their names in the trail.
LISTS = {"home": "Dashboard", "dashboard": "Dashboard", "calibration:calibrations": "Calibrations",
         "calibration:cameras": "Cameras", "calibration:customers": "Customers",
         "calibration:calibrators": "Calibrators", "calibration:equipment": "Equipment", "audit:events": "Audit log"}
SESSION_KEY = "breadcrumbs_list"
DEFAULT_LIST = {Customer: "calibration:customers", Camera: "calibration:cameras",
                Calibration: "calibration:calibrations", Plate: "calibration:calibrations",
                Calibrator: "calibration:calibrators", Equipment: "calibration:equipment"}
# Records outside the customer › camera › calibration tree, each led by its own list only.
STANDALONE = {Calibrator: "calibration:calibrators", Equipment: "calibration:equipment"}


class RememberListMiddleware:
    """Keeps the last list page a user saw (its URL name and full path) in their session."""

    def __init__(self, get_response):
        self.get_response = get_response

    def __call__(self, request):
        response = self.get_response(request)
        match = getattr(request, "resolver_match", None)
        if (request.method == "GET" and response.status_code == 200 and match is not None
                and match.view_name in LISTS and hasattr(request, "session")):
            seen = [match.view_name, request.get_full_path()]
            if request.session.get(SESSION_KEY) != seen:  # the session is written only when it changes
                request.session[SESSION_KEY] = seen
        return response


def ancestors(obj) -> list:
    """The record and the records it belongs to, outermost first."""
    if isinstance(obj, Plate):
        return [*ancestors(obj.calibration), obj]
    if isinstance(obj, Calibration):
        return [*ancestors(obj.camera), obj]
    if isinstance(obj, Camera):
        return [obj.customer, obj]
    return [obj]


def label(obj) -> str:
    """A record's name in a trail: its own, but a calibration's number without its camera (named before it)."""
    return f"Calibration #{obj.pk}" if isinstance(obj, Calibration) else str(obj)


def trail(request, obj, last: str | None = None) -> list[tuple[str, str | None]]:
    """(name, link) from the list the user came from to ``obj`` (or, with ``last``, to a page of it);
    the current page has no link."""
    remembered = request.session.get(SESSION_KEY) if hasattr(request, "session") else None
    records = ancestors(obj)
    # a list leads only the trails it can reach: the calibrators' list leads a calibrator's alone
    own = STANDALONE.get(type(obj))
    if remembered and (remembered[0] == own if own else remembered[0] not in STANDALONE.values()):
        lead = (LISTS[remembered[0]], remembered[1])
    else:
        name = DEFAULT_LIST.get(type(obj), "home")
        lead = (LISTS[name], reverse(name))
    steps = [lead] + [(label(r), r.get_absolute_url()) for r in records]
    if last is None:
        steps[-1] = (steps[-1][0], None)
    else:
        steps.append((last, None))
    return steps
