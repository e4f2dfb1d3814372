"""Faults of the server's surroundings answered as 503 Service Unavailable.

While the database restarts, or when a stored file fails its SHA-256 check,
a request cannot be served; it gets a short 503 page (JSON under /api/)
that touches neither the database nor the session, and the fault is logged.
"""

import logging

from django.db import InterfaceError, OperationalError
from django.http import HttpResponse, JsonResponse
from django.template.loader import render_to_string

from calibration.storage import StoredFileDamaged

logger = logging.getLogger("calibration.unavailable")

REASONS = {
    (OperationalError, InterfaceError): ("database", "The database cannot be reached just now; please try again "
                                                     "in a few seconds."),
    StoredFileDamaged: ("storage", "A stored file failed its integrity check; the laboratory has been told."),
}


class UnavailableMiddleware:
    def __init__(self, get_response):
        self.get_response = get_response

    def __call__(self, request):
        return self.get_response(request)

    def process_exception(self, request, exception):
        reason = next((REASONS[kind] for kind in REASONS if isinstance(exception, kind)), None)
        if reason is None:
            return None
        what, message = reason
        logger.error("%s unavailable for %s %s: %s", what, request.method, request.path, exception,
                     extra={"status_code": 503})
        if request.path.startswith("/api/"):
            response = JsonResponse({"detail": message}, status=503)
        else:
            response = HttpResponse(render_to_string("503.html", {"message": message}), status=503)
        response["Retry-After"] = "5" if what == "database" else "3600"
        return response
