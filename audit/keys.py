"""The audit log's HMAC keys, from ``AUDIT_KEYS``: parsed without Django's models, so that the production
settings and a system check refuse a malformed value at start-up."""

import re

from django.core.exceptions import ImproperlyConfigured

MIN_KEY_BYTES = 32
KEY_ID = re.compile(r"[A-Za-z0-9_.-]{1,20}")


def parse_audit_keys(text: str) -> dict[str, bytes]:
    """The keys by id of an ``AUDIT_KEYS`` value ("id:secret,id:secret"; the first signs new events).

    Raises
    ------
    ImproperlyConfigured
        An entry that is not ``id:secret``, an id used twice, or a secret shorter than 32 bytes: a malformed
        list is refused whole, never cut silently (a secret holds no comma)."""
    keys = {}
    for number, item in enumerate(text.split(","), start=1):
        key_id, colon, secret = item.strip().partition(":")
        where = f"AUDIT_KEYS entry {number}"
        if not colon or not KEY_ID.fullmatch(key_id):
            raise ImproperlyConfigured(f"{where} is not id:secret (an id of letters, digits, '_', '.', '-'; "
                                       "README, Serving in production)")
        if key_id in keys:
            raise ImproperlyConfigured(f"{where}: the id {key_id!r} is used twice")
        if len(secret.encode()) < MIN_KEY_BYTES:
            raise ImproperlyConfigured(f"{where} ({key_id}): the secret has {len(secret.encode())} bytes; at least "
                                       f"{MIN_KEY_BYTES} are needed (e.g. python -c \"import secrets; "
                                       "print(secrets.token_hex(32))\")")
        keys[key_id] = secret.encode()
    return keys
