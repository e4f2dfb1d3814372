"""Faults of the server's surroundings answered as 503 Service Unavailable.

While the database restarts, when the file storage cannot be reached (a
bucket missing, its credentials refused, its endpoint down), or when a stored
file fails its SHA-256 check, a request cannot be served; it gets a short 503 page (JSON under /api/)
that touches neither the database nor the session, and the fault is logged.
"""

import logging

from django.contrib.sessions.exceptions import SessionInterrupted
from django.contrib.sessions.middleware import SessionMiddleware as DjangoSessionMiddleware
from django.db import InterfaceError, OperationalError
from django.http import HttpResponse, JsonResponse
from django.template.loader import render_to_string
from django.views.debug import ExceptionReporter

from common.storage import StorageUnavailable, StoredFileDamaged

logger = logging.getLogger("calibration.unavailable")

# The database's errors of a lost or refused connection.
DATABASE_FAULTS = (OperationalError, InterfaceError)

REASONS = {
    DATABASE_FAULTS: ("database", "The database cannot be reached just now; please try again "
                                                     "in a few seconds."),
    StoredFileDamaged: ("storage", "A stored file failed its integrity check; the laboratory has been told."),
    # the reason (which bucket, which key) is logged and shown to staff by readiness, never on a public page
    StorageUnavailable: ("file storage", "The laboratory's file storage cannot be reached just now; nothing was "
                                         "saved. Please try again later; the laboratory has been told."),
}
RETRY_AFTER_S = {"database": "5", "file storage": "60", "storage": "3600"}


class UnavailableMiddleware:
    def __init__(self, get_response):
        self.get_response = get_response

    def __call__(self, request):
        response = self.get_response(request)
        if response.status_code != 404 or not response.get("Content-Type", "").startswith("text/html"):
            return response
        if request.path.startswith("/api/"):
            # a URL under /api/ that matches nothing (a malformed id): JSON, in every configuration
            return JsonResponse({"detail": "Not found."}, status=404)
        from django.conf import settings

        if settings.DEBUG and not getattr(response, "lab_page", False) and not _superuser(request):
            # With DEBUG on (``make run``) Django answers a 404, an unknown address or a view's Http404, with
            # its debug page, which lists every URL of the site: a superuser's alone, everyone else gets the
            # lab's page. (A 403 is the lab's 403.html in every configuration; a server error's page is
            # ``LabExceptionReporter``'s.)
            return not_found(request)
        return response

    def process_exception(self, request, exception):
        return unavailable_response(request, exception)


class SessionMiddleware(DjangoSessionMiddleware):
    """Django's, but a session that cannot be saved after the view because the database has just gone (it is
    restarting) is answered as that fault, a 503 to try again: a session being updated raises Django's
    SessionInterrupted (a 500 in production, found by ``bench/load.py --faults``), a new one the database's
    own error (an outside tester's case: an invitation's token put in an anonymous session). A session
    deleted by a concurrent logout stays Django's answer."""

    def process_response(self, request, response):
        try:
            return super().process_response(request, response)
        except (SessionInterrupted, *DATABASE_FAULTS) as interrupted:
            fault = _database_fault(interrupted)
            if fault is None:
                raise
            return unavailable_response(request, fault)


def _database_fault(exception):
    """The lost connection behind ``exception`` (its causes and the exceptions it was raised while handling),
    if there is one."""
    seen = set()
    while exception is not None and id(exception) not in seen:
        if isinstance(exception, DATABASE_FAULTS):
            return exception
        seen.add(id(exception))
        exception = exception.__cause__ or exception.__context__
    return None


def _superuser(request) -> bool:
    user = getattr(request, "user", None)
    return user is not None and user.is_superuser


class LabExceptionReporter(ExceptionReporter):
    """Django's debug page of a failed request (DEBUG on, ``make run``), which shows the settings, for a
    superuser; for everyone else the lab's own page, with the status Django chose (500, or 400 for a
    suspicious request). Django logs the traceback either way (``django.request``)."""

    def get_traceback_html(self):
        return super().get_traceback_html() if _superuser(self.request) else render_to_string("500.html")

    def get_traceback_text(self):
        if _superuser(self.request):
            return super().get_traceback_text()
        return "The server failed to answer; the laboratory has been told.\n"


def unavailable_response(request, exception):
    """The 503 answer to a fault of the database or the storage; None for any other exception.
    Also for middleware that touches the database before the view (config.security)."""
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
    response["Retry-After"] = RETRY_AFTER_S[what]
    return response


def _json_or_page(request, status: int, detail: str, template: str):
    """Under /api/ every error is ``{"detail": ...}``, as DRF's own; elsewhere the page."""
    if request.path.startswith("/api/"):
        return JsonResponse({"detail": detail}, status=status)
    from django.shortcuts import render

    response = render(request, template, status=status)
    response.lab_page = True
    return response


def not_found(request, exception=None):
    return _json_or_page(request, 404, "Not found.", "404.html")


def server_error(request):
    if request.path.startswith("/api/"):
        return JsonResponse({"detail": "The server failed to answer; the laboratory has been told."}, status=500)
    return HttpResponse(render_to_string("500.html"), status=500)


def api_error_responses(result, generator, request, public):
    """drf-spectacular post-processing: every operation documents the errors the API answers,
    with the one body they share (``{"detail": ...}``; uploads ``{"errors": [...]}`` on 400)."""
    components = result.setdefault("components", {}).setdefault("schemas", {})
    components.setdefault("Error", {"type": "object", "properties": {"detail": {"type": "string"}},
                                    "required": ["detail"]})
    # 400: DRF's field errors ({"field": ["message", ...]}), {"detail": ...}, or an upload's {"errors": [...]}
    components.setdefault("ValidationErrors", {"type": "object", "additionalProperties": True,
                                               "minProperties": 1})
    error = {"content": {"application/json": {"schema": {"$ref": "#/components/schemas/Error"}}}}
    invalid = {"content": {"application/json": {"schema": {"$ref": "#/components/schemas/ValidationErrors"}}}}
    described = {"400": "Invalid input", "401": "Not authenticated", "403": "Not allowed for this account",
                 "404": "No such object (or not yours)", "405": "Method not allowed",
                 "409": "Not allowed in the record's state (frozen, or not at that workflow step)",
                 "413": "Request body too large", "429": "Too many requests", "500": "Server error",
                 "503": "Database or storage unavailable; try again"}
    for path in result.get("paths", {}).values():
        for method, operation in path.items():
            if method not in ("get", "post", "put", "patch", "delete"):
                continue
            responses = operation.setdefault("responses", {})
            for code, description in described.items():
                responses.setdefault(code, {"description": description, **(invalid if code == "400" else error)})
    return result
