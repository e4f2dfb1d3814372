"""Seals: the records that matter, covered by the audit chain.

The chain covers events; an insider with the database could still change the
records they describe: an issued certificate's row or snapshot, a stored file's
SHA-256 (with the file), a password hash (and sign as the signatory), a role or
an authorisation. Each save of such a record appends a *seal* event holding its
facts (a password hash only as an HMAC with the audit key), and
``verify_audit`` compares every record with its newest seal: a record changed
outside the application, or one without a seal, is reported.
"""

import hmac
import json

from audit import log as audit
from audit.models import AuditEvent

# The facts of each sealed model: what a certificate, a file or an account's power rests on.
SEALED = {
    "reports.certificate": ("number", "revision", "calibration_id", "amends_id", "reason", "certified_id",
                            "customer_id", "snapshot", "verification_key", "sha256", "stored_as", "issued_at",
                            "signatory_id", "signatory_role", "superseded_at", "dcc_sha256", "dcc_stored_as"),
    "calibration.rtable": ("plate_id", "diameter", "file_name", "stored_as", "sha256", "supersedes_id",
                           "superseded_at"),
    "calibration.fiducialfile": ("plate_id", "file_name", "stored_as", "sha256", "supersedes_id", "superseded_at"),
    "calibration.calibratorconfiguration": ("calibrator_id", "file_name", "stored_as", "sha256", "calibrated_on",
                                            "calibration_due", "certificate_stored_as", "certificate_sha256",
                                            "u_r_mm", "u_beta_deg", "u_center_mm", "scale_ppm", "flatness_mm",
                                            "u_tip_repeat_deg", "u_temperature_c", "expansion_ppm_per_k",
                                            "decentring_mm"),
    "calibration.equipmentcertificate": ("equipment_id", "number", "calibrated_on", "calibration_due", "stored_as",
                                         "sha256", "repeatability_mm", "scale_ppm", "flatness_mm"),
    "calibration.authorisation": ("user_id", "work", "valid_from", "valid_until", "granted_by_id", "revoked_on",
                                  "revoked_by_id"),
    "calibration.staffprofile": ("user_id", "title"),
    "auth.user": ("username", "is_active", "is_staff", "is_superuser", "roles", "credential"),
}


def sealed_models(get_model=None):
    """The sealed models (``get_model``: a migration's ``apps.get_model``; default the project's)."""
    from django.apps import apps

    get_model = get_model or apps.get_model
    return [get_model(*label.split(".")) for label in SEALED]


def _plain(value):
    return json.loads(json.dumps(value, default=str))


def facts(obj) -> dict:
    """The sealed facts of a record as the audit log stores them (a password hash only as its HMAC)."""
    found = {}
    for name in SEALED[obj._meta.label_lower]:
        if name == "roles":
            found[name] = sorted(group.name for group in obj.groups.all())
        elif name == "credential":
            found[name] = _credential(obj)
        else:
            found[name] = getattr(obj, name)
    return _plain(found)


def _latest_seal(obj) -> AuditEvent | None:
    return (AuditEvent.objects.filter(kind=AuditEvent.Kind.SEAL, object_type=obj._meta.label_lower,
                                      object_id=str(obj.pk)).order_by("-id").first())


def seal(obj, *, user=None) -> None:
    """Append a seal of ``obj`` when its facts differ from its newest seal (in the caller's transaction)."""
    current = facts(obj)
    latest = _latest_seal(obj)
    if latest is not None and _same(latest, current, obj):
        return
    audit.record(AuditEvent.Kind.SEAL, user=user, obj=obj, data={"facts": current})


def _credential(obj, key_id: str | None = None) -> str:
    return audit.sign(f"credential:{obj.pk}:{obj.password}".encode(), key_id)


def _differences(event: AuditEvent, obj) -> list[str]:
    """The sealed facts in which ``obj`` differs from the seal ``event`` (the credential by its HMAC, with the
    event's own key)."""
    if event.key_id and event.key_id not in audit.audit_keys():
        return []  # sealed with a key this server no longer holds: the chain check reports the event
    sealed, current = dict(event.data.get("facts", {})), facts(obj)
    changed = sorted(name for name in set(sealed) | set(current)
                     if name != "credential" and sealed.get(name) != current.get(name)
                     # a fact sealed only since a later release: an older seal agrees with its empty value
                     and not (name not in sealed and current.get(name) in ("", None)))
    if "credential" in sealed or "credential" in current:
        expected = _credential(obj, event.key_id or None)
        if not hmac.compare_digest(str(sealed.get("credential", "")), expected):
            changed.append("credential")
    return changed


def _same(event: AuditEvent, current: dict, obj) -> bool:
    return not _differences(event, obj)


def check() -> list[str]:
    """Every sealed record against its newest seal: the problems found (empty when all agree)."""
    latest = {}
    for event in AuditEvent.objects.filter(kind=AuditEvent.Kind.SEAL).order_by("id").iterator():
        latest[(event.object_type, event.object_id)] = event
    problems = []
    for model in sealed_models():
        label = model._meta.label_lower
        queryset = model.objects.order_by("pk")
        if label == "auth.user":
            queryset = queryset.prefetch_related("groups")
        for obj in queryset.iterator(chunk_size=500):
            event = latest.get((label, str(obj.pk)))
            name = f"{model._meta.verbose_name} {obj.pk}"
            if event is None:
                problems.append(f"{name}: no seal in the audit log (written outside the application?)")
            elif changed := _differences(event, obj):
                problems.append(f"{name}: differs from its seal (event {event.id}) in {', '.join(changed)}: "
                                "changed outside the application")
    return problems
