"""``/healthz``: can this application server answer? For load balancers and the fault tests.

200 when the database answers a query and the file storage can be listed;
503 naming what failed otherwise (the storage's reason in words, without its
bucket or folder: that is for readiness and ``check``, which staff see).
Public, no session, nothing recorded.
"""

from django.db import connection
from django.http import JsonResponse
from django.views.decorators.cache import never_cache

from common import storage


@never_cache
def healthz(request):
    checks = {}
    try:
        with connection.cursor() as cursor:
            cursor.execute("SELECT 1")
        checks["database"] = "ok"
    except Exception as error:  # noqa: BLE001 - any failure means "not healthy", reported by name
        checks["database"] = f"failed: {type(error).__name__}"
    try:
        trouble = storage.unavailable()  # a listing: a missing bucket fails it, not a question about one file
        checks["storage"] = "ok" if trouble is None else f"failed: {trouble.reason}"
    except Exception as error:  # noqa: BLE001
        checks["storage"] = f"failed: {type(error).__name__}"
    healthy = all(value == "ok" for value in checks.values())
    response = JsonResponse({"status": "ok" if healthy else "unavailable", **checks}, status=200 if healthy else 503)
    if not healthy:  # as every other 503 of the site: try again shortly
        response["Retry-After"] = "5"
    return response
