"""Records: customers, cameras, calibrations, their plates and specifications, created and changed with an audit
event of every value; a revision of an issued calibration; the rules that freeze a calibration under review."""


from django.core.exceptions import FieldDoesNotExist, ValidationError
from django.db import models, transaction
from simple_history.utils import bulk_create_with_history

from accounts.abilities import ALLOWED, Ability, may, refused
from accounts.models import StaffProfile
from calibration.models import (
    REVISION_FIELDS,
    Calibration,
    Camera,
    Customer,
    FiducialFile,
    Measurement,
    Plate,
    Reduction,
    RTable,
    Specification,
)
from calibration.selectors import active_fiducial_file, active_rtables
from common import events
from common.events import EventKind
from equipment.models import Calibrator, Equipment


def editable(calibration) -> Ability:
    """A calibration changes only while it is in progress (or sent back)."""
    if calibration.is_editable:
        return ALLOWED
    status = calibration.get_status_display().lower()
    after = (" (a correction is an amendment of its certificate)." if calibration.status == calibration.Status.ISSUED
             else " unless a reviewer sends it back.")
    return refused(f"Calibration #{calibration.pk} is {status}: its plates and records no longer change{after}")


def change_calibration(user, calibration) -> Ability:
    """Edit the calibration, add plates, upload, reduce: a technician's, while it is in their hands."""
    return may(user, "calibration") and editable(calibration)


class CalibrationFrozen(Exception):
    """The calibration is under review or issued: its plates and records no longer change."""


def check_editable(calibration: Calibration) -> None:
    """Refuse any change to a calibration that has left the technician's hands."""
    if not (ability := editable(calibration)):
        raise CalibrationFrozen(ability.reason)


def plate_create(*, calibration: Calibration, label: str, orientation_deg: float = 0.0, notes: str = "",
                 user=None) -> Plate:
    with transaction.atomic(durable=True):
        check_editable(Calibration.objects.select_for_update().get(pk=calibration.pk))
        plate = Plate(calibration=calibration, label=label, orientation_deg=orientation_deg, notes=notes)
        plate.full_clean()
        plate.save()
        events.record(EventKind.RECORD, user=user, obj=plate, data={
            "action": "created", "calibration": calibration.pk, "label": label, "orientation_deg": orientation_deg})
    return plate


class RecordRefused(Exception):
    """An edit of a record that would change what an issued certificate states."""


# What identifies a camera on its certificates: fixed once one is issued.
CAMERA_IDENTITY = ("customer", "make", "model", "serial", "lens_make", "lens_model", "lens_serial")


Record = Customer | Camera | Calibrator | Calibration | StaffProfile


EDITED = "edited"  # a record's history entry of a change through these services (its history_change_reason)


def record_create(*, model: type[Record], fields: dict, user=None, through: str = "") -> Record:
    """A new customer, camera, calibrator or calibration from clean ``fields`` (model field names),
    checked by the model's own rules (``full_clean``), with an audit event of its values. A plate or a
    specification only in a calibration still in progress (CalibrationFrozen)."""
    check_record_create(model, fields)
    fields = _one_line_and_lf(model, fields)
    with transaction.atomic():
        obj = model(**fields)
        obj.full_clean()
        # who, in the record's history, and that it was an edit (not a workflow step): a calibration's editors
        # are its contributors (reports/abilities.py)
        obj._history_user, obj._change_reason = user, EDITED
        obj.save()
        events.record(EventKind.RECORD, user=user, obj=obj, data={
            "action": "created", "changes": {name: [None, _plain(value)] for name, value in fields.items()},
            **({"through": through} if through else {})})
    return obj


def record_update(*, obj: Record, fields: dict, user=None) -> Record:
    """Change a record's ``fields``, with an audit event that lists every changed field (old and new values);
    when no value differs, nothing is written and no event recorded.

    Raises
    ------
    RecordRefused
        A camera with an issued calibration whose identity would change, or a
        calibration whose configuration would change under reduced plates.
    CalibrationFrozen
        An edit of a calibration that is no longer in progress.
    django.core.exceptions.ValidationError
        The model's rules refuse the values; nothing is saved.
    """
    model = type(obj)
    fields = _one_line_and_lf(model, fields)
    with transaction.atomic():
        record = model.objects.select_for_update().get(pk=obj.pk)
        pairs = {name: (_plain(getattr(record, name)), _plain(value)) for name, value in fields.items()}
        changes = {name: [old, new] for name, (old, new) in pairs.items() if old != new}
        if not changes:  # a form saved unchanged changes nothing: no write, no event
            return record
        check_record_change(record, changes)
        for name, value in fields.items():
            setattr(record, name, value)
        record.full_clean()
        record._history_user, record._change_reason = user, EDITED
        record.save()
        events.record(EventKind.RECORD, user=user, obj=record, data={"action": "changed", "changes": changes})
    return record


def calibration_create(*, fields: dict, technician, user=None, through: str = "") -> Calibration:
    """A new calibration in progress, measured by ``technician``."""
    return record_create(model=Calibration, fields={**fields, "technician": technician}, user=user, through=through)


def calibration_revise(*, calibration: Calibration, user, reason: str) -> Calibration:
    """A new calibration in progress that corrects ``calibration`` (issued): a draft copy of its conditions,
    its plates, their active files (the same stored bytes, under new rows that keep who uploaded them) and
    their current reductions (the same results, made by the same people). The technician then changes what
    was wrong (replace an r-table, add a fiducial file, fix a condition) and it goes through readiness,
    review and issue again; the revised calibration and its records are not touched. Runs in the caller's
    transaction."""
    revision = Calibration(**{name: getattr(calibration, name) for name in REVISION_FIELDS},
                           technician=user, revises=calibration, amendment_reason=reason)
    revision.full_clean()
    revision.save()
    copied = {"plates": 0, "rtables": 0, "fiducial_files": 0, "reductions": 0}
    for plate in calibration.plates.order_by("label"):
        new_plate = Plate.objects.create(calibration=revision, label=plate.label,
                                         orientation_deg=plate.orientation_deg, notes=plate.notes)
        copied["plates"] += 1
        rtables = {}
        for rtable in active_rtables(plate):
            rtables[rtable.pk] = copy = RTable.objects.create(
                plate=new_plate, diameter=rtable.diameter, file_name=rtable.file_name, stored_as=rtable.stored_as,
                sha256=rtable.sha256, uploaded_by=rtable.uploaded_by)
            bulk_create_with_history([
                Measurement(rtable=copy, bank=m.bank, beta_nominal_deg=m.beta_nominal_deg, r_mm=m.r_mm, line=m.line)
                for m in rtable.measurements.all()], Measurement, default_user=user)
            copy._related_inserted = True  # its seal holds its measurements, inserted in bulk after it
            copy.save_without_historical_record(update_fields=["sha256"])
            copied["rtables"] += 1
        fiducials = active_fiducial_file(plate)
        if fiducials is not None:
            FiducialFile.objects.create(plate=new_plate, file_name=fiducials.file_name,
                                        stored_as=fiducials.stored_as, sha256=fiducials.sha256,
                                        uploaded_by=fiducials.uploaded_by)
            copied["fiducial_files"] += 1
        reduction = plate.reductions.first()  # the plate's current one
        if reduction is not None and set(reduction.rtables.values_list("pk", flat=True)) <= set(rtables):
            copy = Reduction.objects.create(
                plate=new_plate, configuration=reduction.configuration, orientation_deg=reduction.orientation_deg,
                fit_min_deg=reduction.fit_min_deg, cfl_criterion=reduction.cfl_criterion,
                reducer_version=reduction.reducer_version, result=reduction.result, efl_mm=reduction.efl_mm,
                cfl_mm=reduction.cfl_mm, epsilon_deg=reduction.epsilon_deg,
                point_of_symmetry_x_mm=reduction.point_of_symmetry_x_mm,
                point_of_symmetry_y_mm=reduction.point_of_symmetry_y_mm, created_by=reduction.created_by)
            copy.rtables.set([rtables[pk] for pk in reduction.rtables.values_list("pk", flat=True)])
            copied["reductions"] += 1
    specification = Specification.objects.filter(calibration=calibration).first()
    if specification is not None:  # the limits and the rule agreed with the customer stay, to be changed
        Specification.objects.create(calibration=revision, created_by=user, **{
            name: getattr(specification, name) for name in ("rule", "agreed_with", *Specification.LIMITS)})
    events.record(EventKind.RECORD, user=user, obj=revision, data={
        "action": "revision", "revises": calibration.pk, "reason": reason, "copied": copied})
    return revision


def specification_record(*, calibration: Calibration, fields: dict, user=None) -> Specification:
    """Record (or change) the customer's specification of a calibration in progress: its limits and the
    decision rule agreed with the customer. Audited; a change is in its history."""
    check_editable(calibration)
    existing = Specification.objects.filter(calibration=calibration).first()
    if existing is not None:
        return record_update(obj=existing, fields=fields, user=user)
    return record_create(model=Specification, fields={**fields, "calibration": calibration, "created_by": user},
                         user=user)


def _one_line_and_lf(model, fields: dict) -> dict:
    """Text as every page shows and saves it again: a one-line field (a name, a serial) holds no line break
    (a browser's one-line input drops it, so a save of the page would change the record), and a multi-line
    text's line breaks are stored as LF (a browser posts CR LF). ValidationError at the field."""
    found, refused = dict(fields), {}
    for name, value in fields.items():
        if not isinstance(value, str):
            continue
        try:
            field = model._meta.get_field(name)
        except FieldDoesNotExist:
            continue
        if isinstance(field, models.TextField):
            found[name] = value.replace("\r\n", "\n").replace("\r", "\n")
        elif isinstance(field, models.CharField) and ("\n" in value or "\r" in value):
            refused[name] = "One line: this field holds no line break."
    if refused:
        raise ValidationError(refused)
    return found


def check_record_create(model, fields: dict) -> None:
    """The services' rules on a new record: the parts of a calibration are added while it is editable
    (CalibrationFrozen). The admin's add forms ask it too."""
    if model in (Plate, Specification) and fields.get("calibration") is not None:
        check_editable(fields["calibration"])


def check_record_change(before, changes: dict) -> None:
    """The services' rules on changing a record (``changes``: field -> [old, new]); RecordRefused or
    CalibrationFrozen with the reason. The admin's forms ask it too, so that a refusal is a form error there."""
    if isinstance(before, Plate) and "calibration" in changes:
        raise RecordRefused(f"Plate {before.label} belongs to calibration #{before.calibration_id}: a plate, its "
                            "files and its reductions never move to another calibration. Add a plate there.")
    if isinstance(before, (Plate, Specification)):  # parts of a calibration change while it is editable
        check_editable(before.calibration)
    if isinstance(before, Calibration):
        check_editable(before)
        if "configuration" in changes and before.plates.filter(reductions__isnull=False).exists():
            raise RecordRefused(f"Calibration #{before.pk} has reduced plates: its calibrator configuration "
                                "cannot change under them (start a new calibration, or remove the plates' "
                                "reductions by re-measuring on the new configuration).")
    if isinstance(before, Equipment) and "kind" in changes:
        used = Calibration.objects.filter(models.Q(comparator=before) | models.Q(thermometer=before))
        if used.exists():
            raise RecordRefused(f"The {before.get_kind_display().lower()} {before} is recorded as used by "
                                f"calibration #{used.first().pk}: its kind cannot change (it would leave that "
                                "calibration without it). Record a new item instead.")
    if hasattr(before, "lens_serial"):  # a camera
        locked = [name for name in CAMERA_IDENTITY if name in changes]
        if locked and before.calibrations.filter(status=Calibration.Status.ISSUED).exists():
            raise RecordRefused(f"Camera {before} has issued certificates, which state its identity: "
                                f"{', '.join(locked)} cannot change. Record a new camera instead.")


def _plain(value):
    """A field's value as the audit log stores it."""
    return value.pk if hasattr(value, "pk") else value
