"""Security headers that Django 5.2 does not set itself."""

# No inline scripts anywhere: the pages' few scripts are files under static/.
# Inline styles stay allowed for the figures' own <style> (matplotlib's SVG).
CONTENT_SECURITY_POLICY = "; ".join([
    "default-src 'self'",
    "script-src 'self'",
    "style-src 'self' 'unsafe-inline'",
    "img-src 'self' data:",
    "font-src 'self'",
    "object-src 'none'",
    "base-uri 'self'",
    "form-action 'self'",
    "frame-ancestors 'none'",
])


class SecurityHeadersMiddleware:
    def __init__(self, get_response):
        self.get_response = get_response

    def __call__(self, request):
        response = self.get_response(request)
        response.headers.setdefault("Content-Security-Policy", CONTENT_SECURITY_POLICY)
        response.headers.setdefault("Cross-Origin-Opener-Policy", "same-origin")
        response.headers.setdefault("Permissions-Policy", "camera=(), microphone=(), geolocation=()")
        return response


class RequestSizeMiddleware:
    """Refuse a request body larger than the limit before anything reads it (413).

    Anonymous requests get the smaller ``MAX_ANONYMOUS_REQUEST_BYTES`` (a
    certificate PDF to verify is under 1 MB); signed-in staff the larger
    ``MAX_REQUEST_BYTES`` (an upload of several r-tables). A body without a
    Content-Length (chunked) is refused when it is not from a signed-in user:
    the proxy in front should cap bodies too (README, Serving in production)."""

    def __init__(self, get_response):
        self.get_response = get_response

    def __call__(self, request):
        from django.conf import settings
        from django.db import InterfaceError, OperationalError
        from django.http import JsonResponse
        from django.shortcuts import render

        from config.errors import unavailable_response

        try:
            length = int(request.META.get("CONTENT_LENGTH") or 0)
        except ValueError:
            length = settings.MAX_REQUEST_BYTES + 1
        chunked = "chunked" in request.META.get("HTTP_TRANSFER_ENCODING", "").lower()
        if length <= settings.MAX_ANONYMOUS_REQUEST_BYTES and not chunked:
            return self.get_response(request)  # most requests: no need to know who sent them
        try:
            # a valid API token earns the larger limit; a header alone does not
            signed_in = request.user.is_authenticated or _valid_token(request.META.get("HTTP_AUTHORIZATION", ""))
        except (OperationalError, InterfaceError) as error:  # the session lives in the database
            return unavailable_response(request, error)
        limit = settings.MAX_REQUEST_BYTES if signed_in else settings.MAX_ANONYMOUS_REQUEST_BYTES
        if length > limit or (chunked and not signed_in):
            message = f"The request is larger than {limit // (1024 * 1024)} MB, the limit of this site."
            if request.path.startswith("/api/"):
                return JsonResponse({"detail": message}, status=413)
            return render(request, "413.html", {"message": message}, status=413)
        return self.get_response(request)


def _valid_token(header: str) -> bool:
    """An ``Authorization: Token <key>`` header with a live token of an active account."""
    from rest_framework.exceptions import AuthenticationFailed

    from accounts.tokens import token_for_key

    kind, _, key = header.partition(" ")
    if kind != "Token" or not key.strip():
        return False
    try:
        token_for_key(key.strip())
    except AuthenticationFailed:
        return False
    return True


NUL_REFUSED = "The request holds a NUL character (%00), which no field of this site accepts."


class NulByteMiddleware:
    """Refuse a NUL character in the path, the query or a form field with 400, before a view passes it to
    the database (PostgreSQL refuses NUL in text: it would be a 500)."""

    def __init__(self, get_response):
        self.get_response = get_response

    def __call__(self, request):
        if "\x00" in request.path or _holds_nul(request.GET):
            return _bad_request(request, NUL_REFUSED)
        return self.get_response(request)

    def process_view(self, request, view, args, kwargs):
        form = request.content_type in ("application/x-www-form-urlencoded", "multipart/form-data")
        if request.method == "POST" and form and _holds_nul(request.POST):
            return _bad_request(request, NUL_REFUSED)
        return None

    def process_exception(self, request, exception):
        # a NUL inside a JSON body reaches the driver: psycopg refuses it before PostgreSQL sees it
        if isinstance(exception, ValueError) and "NUL (0x00)" in str(exception):
            return _bad_request(request, NUL_REFUSED)
        return None


def _holds_nul(query) -> bool:
    """A NUL in a query's or a form's names or values."""
    return any("\x00" in text for name, values in query.lists() for text in (name, *values))


def _bad_request(request, message: str):
    from django.http import JsonResponse
    from django.shortcuts import render

    if request.path.startswith("/api/"):
        # both error shapes of the API: DRF's {"detail"} and the uploads' {"errors": [...]}
        return JsonResponse({"detail": message, "errors": [{"file": "request", "line": None, "message": message}]},
                            status=400)
    return render(request, "400.html", {"message": message}, status=400)


class PrivateCacheMiddleware:
    """What a signed-in user sees is theirs alone: no shared cache keeps it and no browser cache stores it
    (``private, no-store``), a page or a download alike: a certificate's PDF, a DCC, a file as received or
    the audit log's CSV left in a shared computer's cache is read by the next person at it."""

    def __init__(self, get_response):
        self.get_response = get_response

    def __call__(self, request):
        response = self.get_response(request)
        # the user as the request found it (evaluated by the view or a middleware): never loaded here, so a
        # lost database while the session is read stays the 503 it was
        user = getattr(request, "_cached_user", None)
        if "Cache-Control" not in response.headers and (
                (user is not None and user.is_authenticated) or request.META.get("HTTP_AUTHORIZATION")):
            response.headers["Cache-Control"] = "private, no-store"
        return response


class IdleTimeoutMiddleware:
    """A signed-in session unused for ``SESSION_IDLE_S`` ends: the next request is logged out and, for a page,
    sent to the login page saying why. The time of the last request is written at most once a minute, so most
    requests write nothing to the session."""

    KEY = "last_seen"

    def __init__(self, get_response):
        self.get_response = get_response

    def __call__(self, request):
        import time

        from django.conf import settings
        from django.contrib import messages
        from django.contrib.auth import logout
        from django.contrib.auth.views import redirect_to_login
        from django.db import InterfaceError, OperationalError

        from config.errors import unavailable_response

        try:
            if request.user.is_authenticated:
                now = int(time.time())
                last = request.session.get(self.KEY)
                if last is not None and now - last > settings.SESSION_IDLE_S:
                    logout(request)
                    if request.method == "GET" and not request.path.startswith("/api/"):
                        messages.info(request, f"You were logged out after {settings.SESSION_IDLE_S // 60} minutes "
                                               "without activity; log in again.")
                        return redirect_to_login(request.get_full_path())
                elif last is None or now - last >= 60:
                    request.session[self.KEY] = now
        except (OperationalError, InterfaceError) as error:  # the session lives in the database
            return unavailable_response(request, error)
        return self.get_response(request)
