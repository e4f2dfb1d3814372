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
            # an API token is checked later, by the view: its header alone earns the larger limit
            signed_in = (request.META.get("HTTP_AUTHORIZATION", "").startswith("Token ")
                         or request.user.is_authenticated)
        except (OperationalError, InterfaceError) as error:  # the session lives in the database
            return unavailable_response(request, error)
        limit = settings.MAX_REQUEST_BYTES if signed_in else settings.MAX_ANONYMOUS_REQUEST_BYTES
        if length > limit or (chunked and not signed_in):
            message = f"The request is larger than {limit // (1024 * 1024)} MB, the limit of this site."
            if request.path.startswith("/api/"):
                return JsonResponse({"detail": message}, status=413)
            return render(request, "413.html", {"message": message}, status=413)
        return self.get_response(request)
