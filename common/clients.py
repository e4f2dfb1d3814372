"""The client's address, as seen through the configured number of trusted proxies.

Behind a TLS proxy every request's REMOTE_ADDR is the proxy's. With
``TRUSTED_PROXY_COUNT = N`` (environment, default 0) the client is the entry
that the nearest of the N proxies saw: the N-th from the right of
X-Forwarded-For, which each proxy appends to. Entries further left came from
the client itself and are never trusted. Login throttling (django-axes), the
audit log and the verification page's rate limit all use this one function.
"""

import ipaddress

from django.conf import settings


def client_address(request) -> str:
    if request is None:
        return ""
    remote = request.META.get("REMOTE_ADDR", "")
    count = settings.TRUSTED_PROXY_COUNT
    if count <= 0:
        return remote
    hops = [hop.strip() for hop in request.META.get("HTTP_X_FORWARDED_FOR", "").split(",") if hop.strip()]
    if len(hops) < count:
        return remote  # fewer hops than proxies: the header did not come through them all
    candidate = hops[-count]
    try:
        return str(ipaddress.ip_address(candidate))
    except ValueError:
        return remote
