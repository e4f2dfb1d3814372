"""Seals: the records that matter, covered by the audit chain.

The chain covers events; an insider with the database could still change the
records they describe: an issued certificate's row or snapshot, a stored file's
SHA-256 (with the file), a password hash (and sign as the signatory), a role or
an authorisation. Each save of such a record appends a *seal* event holding its
facts (a password hash only as an HMAC with the audit key), and
``verify_audit`` compares every record with its newest seal: a record changed
outside the application, or one without a seal, is reported.
"""

import hashlib
import hmac
import json

from audit import log as audit
from audit.models import AuditEvent

# The sealed models, each with the fields its seal leaves out (and why); every other field of the record is a
# fact of its seal, derived from the model (a field added later is sealed with it). The workflow and the
# certificate rest on every one of them: a calibration's status and conditions, who moved it along and
# what they said, the reviewer's decision on the model check, which customer a user reads for.
SEALED = {
    "reports.certificate": (),
    "calibration.rtable": (),
    "calibration.fiducialfile": (),
    "calibration.calibrator": (),
    "calibration.calibratorconfiguration": (),
    "calibration.equipment": (),
    "calibration.equipmentcertificate": (),
    "calibration.authorisation": (),
    "calibration.staffprofile": (),
    "calibration.calibration": (),
    "calibration.specification": (),
    "calibration.modelcheckdecision": (),
    "reports.workflowevent": (),
    "reports.customermembership": (),
    "calibration.customer": (),
    "calibration.camera": (),
    "calibration.plate": (),
    # the history rows that say who edited a calibration, its specification or an authorisation (who is a
    # contributor of a calibration rests on them: reports/abilities.py)
    "calibration.historicalcalibration": (),
    "calibration.historicalspecification": (),
    "calibration.historicalauthorisation": (),
    # results, sealed as their SHA-256 (the seal would copy them whole); a reduction's r-tables by their ids
    "calibration.reduction": ("result",),
    "calibration.certifiedevaluation": ("inputs", "result"),
    # the password hash is sealed as its HMAC ("credential"), the roles as their names; the time of the last
    # login changes at every login and nothing rests on it
    "auth.user": ("password", "last_login"),
}
# Facts a seal derives from a record rather than copies: its results' and its collimators' SHA-256.
_DERIVED = {"auth.user": ("roles", "credential"), "calibration.reduction": ("result_sha256", "rtable_ids"),
            "calibration.certifiedevaluation": ("inputs_sha256", "result_sha256"),
            "calibration.calibratorconfiguration": ("collimators_sha256",),
            "calibration.rtable": ("measurements_sha256",)}


def _sha256_of(value) -> str:
    return hashlib.sha256(json.dumps(value, sort_keys=True, default=str).encode()).hexdigest()


def sealed_fields(model) -> list[str]:
    """The facts of a sealed model's seal: every concrete field but its key and those SEALED leaves out, and
    the derived ones."""
    label = audit.object_type(model)
    left_out = SEALED[label]
    return [f.attname for f in model._meta.concrete_fields if not f.primary_key and f.attname not in left_out
            ] + list(_DERIVED.get(label, ()))


def sealed_models(get_model=None):
    """The sealed models (``get_model``: a migration's ``apps.get_model``; default the project's)."""
    return [audit.model_of(label, get_model) for label in SEALED]


def _plain(value):
    return json.loads(json.dumps(value, default=str))


def facts(obj) -> dict:
    """The sealed facts of a record as the audit log stores them (a password hash only as its HMAC)."""
    found = {}
    for name in sealed_fields(type(obj)):
        if name == "roles":
            found[name] = sorted(group.name for group in obj.groups.all())
        elif name == "credential":
            found[name] = _credential(obj)
        elif name in ("result_sha256", "inputs_sha256"):
            found[name] = _sha256_of(getattr(obj, name.removesuffix("_sha256")))
        elif name == "rtable_ids":
            found[name] = sorted(obj.rtables.values_list("pk", flat=True)) if obj.pk else []
        elif name == "measurements_sha256":
            found[name] = _sha256_of(list(obj.measurements.order_by("pk").values_list(
                "bank", "beta_nominal_deg", "r_mm", "line")) if obj.pk else [])
        elif name == "collimators_sha256":
            found[name] = _sha256_of(list(obj.collimators.order_by("pk").values_list(
                "bank", "azimuth_deg", "beta_nominal_deg", "beta_deg")) if obj.pk else [])
        else:
            found[name] = getattr(obj, name)
    return _plain(found)


def _latest_seal(obj) -> AuditEvent | None:
    return (AuditEvent.objects.filter(kind=AuditEvent.Kind.SEAL, object_type=audit.object_type(type(obj)),
                                      object_id=str(obj.pk)).order_by("-id").first())


def seal(obj, *, user=None, created: bool = False) -> None:
    """Append a seal of ``obj`` when its facts differ from its newest seal (in the caller's transaction). What
    the stored row differed in before this save (``obj._changed_outside``, set by audit/signals.py) is kept in
    the seal, so that a change made outside the application and then saved over stays found."""
    outside, obj._changed_outside = getattr(obj, "_changed_outside", None) or [], None
    current = facts(obj)
    latest = _latest_seal(obj)
    if created and latest is not None:  # a new row under the id of a sealed one: that one was deleted unseen
        outside = [f"a row of this id sealed before (event {latest.id}), deleted outside the application"]
    if latest is not None and not outside and _same(latest, current, obj):
        return
    data = {"facts": current}
    if outside:
        data["changed_outside"] = {"seal": latest.id if latest else None, "facts": outside}
    audit.record(AuditEvent.Kind.SEAL, user=user, obj=obj, data=data)


def _credential(obj, key_id: str | None = None) -> str:
    return audit.sign(f"credential:{obj.pk}:{obj.password}".encode(), key_id)


def _differences(event: AuditEvent, obj) -> list[str]:
    """The sealed facts in which ``obj`` differs from the seal ``event`` (the credential by its HMAC, with the
    event's own key)."""
    if event.key_id and event.key_id not in audit.audit_keys():
        return []  # sealed with a key this server no longer holds: the chain check reports the event
    sealed, current = dict(event.data.get("facts", {})), facts(obj)
    # a fact sealed only since a later release is not in an older seal: compared from the record's next seal
    # (audit/migrations/0006 appends one to every record, keeping what the older seal said)
    changed = sorted(name for name in set(sealed) & set(current)
                     if name != "credential" and sealed.get(name) != current.get(name))
    if "credential" in sealed or "credential" in current:
        expected = _credential(obj, event.key_id or None)
        if not hmac.compare_digest(str(sealed.get("credential", "")), expected):
            changed.append("credential")
    return changed


# Facts the application changes through rows of another table before it saves the record again (a
# configuration's collimators, an r-table's measurements, inserted in bulk after it): the check before that one
# save (the record marked ``_related_inserted`` by the service) leaves them out; before any other save they
# count like every fact.
_CHANGED_BEFORE_SAVE = {"collimators_sha256", "measurements_sha256"}


def unsealed(obj, *, before_save: bool = False) -> list[str]:
    """The facts in which ``obj`` differs from its newest seal; ["no seal"] when it has none (``before_save``:
    as the check before the application saves it again sees them)."""
    latest = _latest_seal(obj)
    if latest is None:
        return ["no seal"]
    found = _differences(latest, obj)
    return [name for name in found if name not in _CHANGED_BEFORE_SAVE] if before_save else found


def _same(event: AuditEvent, current: dict, obj) -> bool:
    return not _differences(event, obj)


def check() -> list[str]:
    """Every sealed record against its newest seal, and every seal against its record: the problems found
    (empty when all agree). The application deletes no sealed record, so a seal whose row is gone names a
    deletion made outside it."""
    latest, problems = {}, []
    for event in AuditEvent.objects.filter(kind=AuditEvent.Kind.SEAL).order_by("id").iterator():
        latest[(event.object_type, event.object_id)] = event
        if outside := event.data.get("changed_outside"):
            before = f"its seal (event {outside['seal']})" if outside.get("seal") else "any seal"
            problems.append(f"{event.object_type} {event.object_id}: its row differed from {before} in "
                            f"{', '.join(outside['facts'])} when the application saved it again (event {event.id}): "
                            "changed outside the application")
    for model in sealed_models():
        label = audit.object_type(model)
        queryset = model.objects.order_by("pk")
        if label == "auth.user":
            queryset = queryset.prefetch_related("groups")
        seen = set()
        for obj in queryset.iterator(chunk_size=500):
            seen.add(str(obj.pk))
            event = latest.get((label, str(obj.pk)))
            name = f"{model._meta.verbose_name} {obj.pk}"
            if event is None:
                problems.append(f"{name}: no seal in the audit log (written outside the application?)")
            elif changed := _differences(event, obj):
                problems.append(f"{name}: differs from its seal (event {event.id}) in {', '.join(changed)}: "
                                "changed outside the application")
        for (object_type, object_id), event in latest.items():
            if object_type == label and object_id not in seen:
                problems.append(f"{model._meta.verbose_name} {object_id}: sealed (event {event.id}) but its row is "
                                "gone: deleted outside the application")
    return problems


def complete(obj) -> None:
    """A seal of ``obj`` with the facts its newest seal lacks (sealed since a later release), keeping what that
    seal said of the others: a change made outside the application before the upgrade stays found."""
    latest = _latest_seal(obj)
    if latest is None:
        seal(obj)
        return
    sealed, current = dict(latest.data.get("facts", {})), facts(obj)
    if set(current) <= set(sealed):
        return
    kept = {**current, **{name: value for name, value in sealed.items() if name in current}}
    audit.record(AuditEvent.Kind.SEAL, obj=obj, data={"facts": kept})
