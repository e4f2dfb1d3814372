"""The append-only, hash-chained event log (who did what, when).

Each event's hash covers its own content and the previous event's hash, so
an edited or deleted row breaks the chain at that point.
"""

import hashlib
import json

from django.db import transaction
from django.utils import timezone

from calibration.models import AuditChain, AuditEvent

GENESIS = "0" * 64


def content_hash(*, event_id, created_at, kind, username, object_type, object_id, data, previous_hash) -> str:
    canonical = json.dumps(
        {"id": event_id, "created_at": created_at.isoformat(), "kind": kind, "username": username,
         "object_type": object_type, "object_id": str(object_id), "data": data, "previous": previous_hash},
        sort_keys=True, separators=(",", ":"), ensure_ascii=False, default=str,
    )
    return hashlib.sha256(canonical.encode()).hexdigest()


def record(kind: str, *, user=None, username: str = "", obj=None, data: dict | None = None) -> AuditEvent:
    """Append one event; joins the caller's transaction, so a rolled-back action leaves no event."""
    name = username or (user.get_username() if user is not None and user.is_authenticated else "")
    object_type = obj._meta.label_lower if obj is not None else ""
    object_id = str(obj.pk) if obj is not None else ""
    data = json.loads(json.dumps(data or {}, default=str))  # what is stored is what is hashed
    with transaction.atomic():
        head, _ = AuditChain.objects.get_or_create(pk=1)
        head = AuditChain.objects.select_for_update().get(pk=1)
        event_id = head.last_id + 1
        created_at = timezone.now()
        digest = content_hash(event_id=event_id, created_at=created_at, kind=kind, username=name,
                              object_type=object_type, object_id=object_id, data=data,
                              previous_hash=head.last_hash)
        event = AuditEvent.objects.create(
            id=event_id, created_at=created_at, kind=kind, username=name, object_type=object_type,
            object_id=object_id, data=data, previous_hash=head.last_hash, hash=digest,
        )
        head.last_id, head.last_hash = event_id, digest
        head.save(update_fields=["last_id", "last_hash"])
    return event


def verify() -> list[str]:
    """Walk the chain; the problems found, first broken link first (empty when intact)."""
    problems = []
    previous_id, previous_hash = 0, GENESIS
    for event in AuditEvent.objects.order_by("id").iterator():
        if event.id != previous_id + 1:
            problems.append(f"event {event.id}: events {previous_id + 1} to {event.id - 1} are missing")
        if event.previous_hash != previous_hash:
            problems.append(f"event {event.id}: its previous hash does not match event {previous_id}")
        expected = content_hash(event_id=event.id, created_at=event.created_at, kind=event.kind,
                                username=event.username, object_type=event.object_type,
                                object_id=event.object_id, data=event.data, previous_hash=event.previous_hash)
        if event.hash != expected:
            problems.append(f"event {event.id}: its content does not match its hash (changed after it was written)")
        previous_id, previous_hash = event.id, event.hash
    head = AuditChain.objects.filter(pk=1).first()
    if head is not None and (head.last_id, head.last_hash) != (previous_id, previous_hash):
        problems.append(f"the chain ends at event {previous_id}, but event {head.last_id} was the last written")
    return problems
