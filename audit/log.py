"""The append-only, hash-chained event log (who did what, when).

Each event's hash covers its own content and the previous event's hash, so
an edited or deleted row breaks the chain at that point. The hash is an
HMAC-SHA256 with a key that lives in the environment, never in the database
(``AUDIT_KEYS``: README, "Serving in production"), so that an insider with
the database alone cannot write a chain that verifies. Each event names the
key it was made with, so keys can be rotated; events written before keys
existed carry none and were plain SHA-256.

Truncation (deleting the newest events and the head with them) is caught by
anchors kept outside the database: every backup's manifest and every issued
certificate's PDF carry the head of the chain, and ``verify_audit --anchor``
checks the chain still holds them.
"""

import hashlib
import hmac
import json
import re
import zlib

from django.conf import settings
from django.db import transaction
from django.utils import timezone

from audit.keys import parse_audit_keys
from audit.models import AuditChain, AuditEvent

GENESIS = "0" * 64
ANCHOR = re.compile(rb"audit-head (\d+) ([0-9a-f]{64})")


def audit_keys() -> dict[str, bytes]:
    """The keys by id, from ``AUDIT_KEYS`` (``parse_audit_keys``)."""
    return parse_audit_keys(settings.AUDIT_KEYS)


def current_key_id() -> str:
    return next(iter(audit_keys()))


def sign(payload: bytes, key_id: str | None = None) -> str:
    """HMAC-SHA256 of ``payload`` with the key ``key_id`` (default: the current one)."""
    key = audit_keys()[key_id or current_key_id()]
    return hmac.new(key, payload, hashlib.sha256).hexdigest()


def content_hash(*, event_id, created_at, kind, username, object_type, object_id, data, previous_hash,
                 key_id="") -> str:
    canonical = json.dumps(
        {"id": event_id, "created_at": created_at.isoformat(), "kind": kind, "username": username,
         "object_type": object_type, "object_id": str(object_id), "data": data, "previous": previous_hash},
        sort_keys=True, separators=(",", ":"), ensure_ascii=False, default=str,
    ).encode()
    if not key_id:  # an event from before keyed hashes
        return hashlib.sha256(canonical).hexdigest()
    return sign(canonical, key_id)


def head() -> tuple[int, str]:
    """(id, hash) of the newest event: what an anchor records."""
    chain = AuditChain.objects.filter(pk=1).first()
    return (chain.last_id, chain.last_hash) if chain is not None else (0, GENESIS)


def anchor_text() -> str:
    event_id, digest = head()
    return f"audit-head {event_id} {digest}"


# Records moved to another app keep the name the log has always given them, as they keep their tables (issue
# #32): a record has one name in the log, in its events and seals before the move and after.
MOVED = {"equipment": ("calibrator", "calibratorconfiguration", "collimator", "equipment", "equipmentcertificate"),
         "accounts": ("staffprofile", "authorisation", "apitoken", "ratewindow")}
LOG_NAMES = {f"{app}.{prefix}{name}": f"calibration.{prefix}{name}"
             for app, names in MOVED.items() for name in names for prefix in ("", "historical")}


def object_type(model) -> str:
    """The name the log gives a model's records ("calibration.calibrator")."""
    label = model._meta.label_lower
    return LOG_NAMES.get(label, label)


def model_of(name: str, get_model=None):
    """The model the log calls ``name``, where it lives now, or, in a migration's state from before a move,
    where it lived then (``get_model``: a migration's ``apps.get_model``; default the project's)."""
    from django.apps import apps

    get_model = get_model or apps.get_model
    try:
        return get_model(*name.split("."))
    except LookupError:
        moved = {old: new for new, old in LOG_NAMES.items()}
        if name not in moved:
            raise
        return get_model(*moved[name].split("."))


def record(kind: str, *, user=None, username: str = "", obj=None, data: dict | None = None) -> AuditEvent:
    """Append one event; joins the caller's transaction, so a rolled-back action leaves no event."""
    name = username or (user.get_username() if user is not None and user.is_authenticated else "")
    name_of_type = object_type(type(obj)) if obj is not None else ""
    object_id = str(obj.pk) if obj is not None else ""
    data = json.loads(json.dumps(data or {}, default=str))  # what is stored is what is hashed
    with transaction.atomic():
        AuditChain.objects.get_or_create(pk=1)
        chain = AuditChain.objects.select_for_update().get(pk=1)
        event_id = chain.last_id + 1
        created_at = timezone.now()
        key_id = current_key_id()
        digest = content_hash(event_id=event_id, created_at=created_at, kind=kind, username=name,
                              object_type=name_of_type, object_id=object_id, data=data,
                              previous_hash=chain.last_hash, key_id=key_id)
        event = AuditEvent.objects.create(
            id=event_id, created_at=created_at, kind=kind, username=name, object_type=name_of_type,
            object_id=object_id, data=data, previous_hash=chain.last_hash, hash=digest, key_id=key_id,
        )
        chain.last_id, chain.last_hash = event_id, digest
        chain.save(update_fields=["last_id", "last_hash"])
    return event


def verify(anchors=()) -> list[str]:
    """Walk the chain; the problems found, first broken link first (empty when intact).

    ``anchors`` are (id, hash) pairs recorded outside the database (backups, issued
    certificates): each must still be in the chain, or the chain was truncated or rewritten."""
    problems = []
    previous_id, previous_hash = 0, GENESIS
    keys = audit_keys()
    hashes = {}
    for event in AuditEvent.objects.order_by("id").iterator():
        if event.key_id and event.key_id not in keys:
            problems.append(f"event {event.id}: made with key {event.key_id!r}, which this server does not hold")
            previous_id, previous_hash = event.id, event.hash
            continue
        if not event.key_id and event.id > settings.AUDIT_UNKEYED_UNTIL:
            problems.append(f"event {event.id}: its hash is not keyed (rewritten without the audit key?)")
        hashes[event.id] = event.hash
        if event.id != previous_id + 1:
            problems.append(f"event {event.id}: events {previous_id + 1} to {event.id - 1} are missing")
        if event.previous_hash != previous_hash:
            problems.append(f"event {event.id}: its previous hash does not match event {previous_id}")
        expected = content_hash(event_id=event.id, created_at=event.created_at, kind=event.kind,
                                username=event.username, object_type=event.object_type,
                                object_id=event.object_id, data=event.data, previous_hash=event.previous_hash,
                                key_id=event.key_id)
        if not hmac.compare_digest(event.hash, expected):
            problems.append(f"event {event.id}: its content does not match its hash (changed after it was written)")
        previous_id, previous_hash = event.id, event.hash
    chain = AuditChain.objects.filter(pk=1).first()
    if chain is not None and (chain.last_id, chain.last_hash) != (previous_id, previous_hash):
        problems.append(f"the chain ends at event {previous_id}, but event {chain.last_id} was the last written")
    for event_id, digest in anchors:
        if event_id == 0:
            continue
        if event_id not in hashes:
            problems.append(f"anchor: event {event_id} is recorded outside the database but no longer in the chain")
        elif hashes[event_id] != digest:
            problems.append(f"anchor: event {event_id} has another hash than the one recorded outside the database")
    return problems


def anchors_in(data: bytes) -> list[tuple[int, str]]:
    """The anchors ``audit-head ID HASH`` found in a file: a manifest, a text file, or a PDF,
    whose metadata may sit in a compressed object stream (each stream inflated, at most 16 MB)."""
    found = ANCHOR.findall(data)
    if data.startswith(b"%PDF"):
        for match in re.finditer(rb"stream\r?\n(.*?)\r?\nendstream", data, re.S):
            try:
                found += ANCHOR.findall(zlib.decompressobj().decompress(match.group(1), 16 * 1024 * 1024))
            except zlib.error:
                continue
    return sorted({(int(event_id), digest.decode()) for event_id, digest in found})


def unsealed(obj) -> list[str]:
    """``obj`` against its newest seal (audit/seals.py): the facts that differ, ["no seal"] without one."""
    from audit import seals

    return seals.unsealed(obj)
