"""The audit log's records: the append-only, hash-chained events and the chain's head (audit/log.py)."""

from django.db import models

from common.events import EventKind


class AuditChain(models.Model):
    """The head of the audit log's hash chain: one row, locked while an event is appended,
    so that events from every application server form one chain."""

    last_id = models.BigIntegerField(default=0)
    last_hash = models.CharField(max_length=64, default="0" * 64)

    class Meta:
        db_table = "calibration_auditchain"

    def __str__(self):
        return f"audit chain at event {self.last_id}"


class AuditEvent(models.Model):
    """One entry of the append-only event log.

    ``hash`` is the SHA-256 of the event's own content together with
    ``previous_hash``, the hash of the event before it: editing or deleting
    any row breaks the chain, and ``manage.py verify_audit`` names where.
    """

    Kind = EventKind

    id = models.BigAutoField(primary_key=True)
    created_at = models.DateTimeField()
    kind = models.CharField(max_length=20, choices=Kind)
    username = models.CharField(max_length=150, blank=True)
    object_type = models.CharField(max_length=50, blank=True)
    object_id = models.CharField(max_length=50, blank=True)
    data = models.JSONField(default=dict)
    previous_hash = models.CharField(max_length=64)
    hash = models.CharField(max_length=64, unique=True)
    key_id = models.CharField(max_length=20, blank=True, help_text="The AUDIT_KEYS key of the hash; empty: SHA-256")

    class Meta:
        db_table = "calibration_auditevent"  # the table it had in the records app: no data moved
        ordering = ["id"]
        indexes = [models.Index(fields=["kind", "created_at"], name="audit_kind_created"),
                   models.Index(fields=["object_type", "object_id"], name="audit_object")]

    def __str__(self):
        return f"#{self.id} {self.kind} {self.username} {self.created_at:%Y-%m-%d %H:%M:%S}"
