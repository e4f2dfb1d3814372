"""One submission per form: a slow action's form carries a fresh token, and the server acts on it once.

The browser already stops a second press (static/js/forms.js); this stops a second request that got
through anyway (a double click before the script ran, a retried POST). The tokens live in the shared
cache for an hour. A form without a token (the API, a script) is not checked here: the services' own
rules (row locks, the workflow's states) still refuse what may not happen twice.
"""

import secrets

from django.core.cache import cache

FIELD = "once"
TTL_S = 3600


def new_token() -> str:
    return secrets.token_urlsafe(16)


def first_time(request) -> bool:
    token = request.POST.get(FIELD, "")
    if not token:
        return True
    return cache.add(_key(token), True, timeout=TTL_S)


def release(request) -> None:
    """The action of this request was refused (nothing was done): its token may act again, so that the same
    form, corrected or simply sent again, is not answered "already received"."""
    token = request.POST.get(FIELD, "")
    if token:
        cache.delete(_key(token))


def _key(token: str) -> str:
    return f"once:{token[:64]}"
