"""One submission per form: a slow action's form carries a fresh token, and the server acts on it once.

The browser already stops a second press (static/js/forms.js); this stops a second request that got
through anyway (a double click before the script ran, a retried POST). The tokens live in the shared
cache for an hour. These forms are the pages' only: a post without a token (a stripped field, a form saved
from another page) is refused, not trusted. The API has no such forms; the services' own rules (row locks,
the workflow's states) refuse there what may not happen twice.
"""

import secrets

from django.core.cache import cache

FIELD = "once"
TTL_S = 3600


def new_token() -> str:
    return secrets.token_urlsafe(16)


ALREADY_RECEIVED = "That request was already received (pressed twice?); it was carried out once, as shown below."
NO_TOKEN = "That form came without its one-time token, so nothing was done: reload the page and send it again."


def refusal(request) -> str | None:
    """None when this post may act (its token is new, and is now used); else why it may not."""
    token = request.POST.get(FIELD, "")
    if not token:
        return NO_TOKEN
    return None if cache.add(_key(token), True, timeout=TTL_S) else ALREADY_RECEIVED


def release(request) -> None:
    """The action of this request was refused (nothing was done): its token may act again, so that the same
    form, corrected or simply sent again, is not answered "already received"."""
    token = request.POST.get(FIELD, "")
    if token:
        cache.delete(_key(token))


def _key(token: str) -> str:
    return f"once:{token[:64]}"
