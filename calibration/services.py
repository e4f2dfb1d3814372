"""Writes: every change to the lab's records goes through one of these.

Each service is keyword-only, runs in one transaction, and validates every
input before it saves anything: a rejected upload leaves the database as it
was.
"""

import hashlib
import re
from dataclasses import dataclass
from pathlib import PurePath

from django.contrib.auth.models import Group, User
from django.core.exceptions import FieldDoesNotExist, ValidationError
from django.db import IntegrityError, models, transaction
from django.utils import timezone
from simple_history.utils import bulk_create_with_history

from calibration import abilities, events, storage
from calibration import reduction as core
from calibration.certification import adjusted_figures, evaluation_inputs, stored_evaluation
from calibration.events import EventKind
from calibration.models import (
    REVISION_FIELDS,
    ApiToken,
    Authorisation,
    Calibration,
    Calibrator,
    CalibratorConfiguration,
    Camera,
    CertifiedEvaluation,
    Collimator,
    Customer,
    Equipment,
    EquipmentCertificate,
    FiducialFile,
    Measurement,
    Plate,
    PlateFile,
    Reduction,
    RTable,
    Specification,
    StaffProfile,
)
from calibration.roles import LAB_ADMIN, ROLE_WORK, STAFF_ROLES
from calibration.selectors import (
    active_fiducial_file,
    active_rtables,
    core_calibrator,
    core_rtable,
    holders,
    lasting_administrators,
    remember_rtable,
    unheld_works,
)
from calibration.tokens import new_token


@dataclass(frozen=True)
class UploadedFile:
    name: str
    content: bytes

    @classmethod
    def received(cls, file, limit: int = core.MAX_FILE_BYTES) -> "UploadedFile":
        """A file of a request, read whole up to one byte more than ``limit``, so that the service says it
        is too large (never a file silently cut to the limit)."""
        return cls(name=file.name, content=file.read(limit + 1))


class CalibrationFrozen(Exception):
    """The calibration is under review or issued: its plates and records no longer change."""


def check_editable(calibration: Calibration) -> None:
    """Refuse any change to a calibration that has left the technician's hands."""
    if not (ability := abilities.editable(calibration)):
        raise CalibrationFrozen(ability.reason)


MAX_FILE_NAME = 255
STORED_SUFFIXES = (".csv", ".xlsx", ".txt", ".pdf")


def _name_error(file, error_class):
    if len(file.name) > MAX_FILE_NAME:
        return error_class(file.name[:40] + "…", None, f"the file name is longer than {MAX_FILE_NAME} characters; "
                                                      "rename the file")
    return None


class NothingChanged(Exception):
    """Every file of an upload is already the plate's, byte for byte: nothing was stored."""

    def __init__(self, names: list[str]):
        self.names = names
        super().__init__(f"{', '.join(names)}: already uploaded, nothing changed.")


class AccountUnchanged(Exception):
    """An account saved as it was: nothing is written, no event recorded."""


def _sha256(file) -> str:
    return hashlib.sha256(file.content).hexdigest()


class UploadRejected(Exception):
    """The upload was refused; ``errors`` are the reasons, file by file."""

    def __init__(self, errors: list[core.ReductionInputError]):
        self.errors = errors
        super().__init__("; ".join(str(e) for e in errors))


def _stored(folder: str, file: UploadedFile) -> dict:
    """The fields that refer to an accepted file's bytes in the file storage.

    The bytes are written by ``_store_files`` as the last step of the
    transaction, once nothing can refuse the upload any more."""
    digest = _sha256(file)
    suffix = PurePath(file.name).suffix.lower()
    if suffix not in STORED_SUFFIXES:  # the stored name never carries what a user typed, only a known kind
        suffix = ".bin"
    return {"stored_as": storage.name_for(folder, digest, suffix), "sha256": digest}


def _store_files(pairs) -> None:
    """Write the bytes of (uploaded file, its record) pairs, as received, before the transaction commits."""
    for file, record in pairs:
        storage.put(record.stored_as, file.content, record.sha256)


def calibrator_configuration_create(
    *,
    calibrator: Calibrator,
    file: UploadedFile,
    user=None,
    traceability: str = "",
    calibrated_on=None,
    calibration_due=None,
    uncertainties: dict | None = None,
    certificate: dict | None = None,
) -> CalibratorConfiguration:
    """A new configuration of ``calibrator`` from a calibrator file.

    ``uncertainties`` may give the configuration's own standard uncertainties
    (``u_r_mm``, ``u_beta_deg``, ``u_center_mm``, ``scale_ppm``, ``flatness_mm``, ``u_tip_repeat_deg``,
    ``u_temperature_c``, ``decentring_mm``) and ``expansion_ppm_per_k``; those left out or None are the
    laboratory's settings.

    ``certificate`` may give the calibrator's own calibration certificate: ``issuer``, ``number`` and
    ``file`` (an UploadedFile, kept as received).

    Raises
    ------
    UploadRejected
        The file is not a calibrator file; nothing is saved.
    """
    certificate = dict(certificate or {})
    certificate_file = certificate.pop("file", None)
    if certificate_file is not None and (problem := certificate_file_problem(certificate_file)):
        raise UploadRejected([core.CalibratorError(certificate_file.name[:40], None,
                                                   f"the calibrator's certificate: {problem}")])
    if (error := _name_error(file, core.CalibratorError)) is not None:
        raise UploadRejected([error])
    try:
        parsed = core.read_calibrator(file.content, name=file.name)
    except core.CalibratorError as error:
        raise UploadRejected([error]) from None
    with transaction.atomic():
        configuration = CalibratorConfiguration(
            calibrator=calibrator,
            file_name=file.name,
            **_stored("calibrators", file),
            traceability=traceability,
            calibrated_on=calibrated_on,
            calibration_due=calibration_due,
            created_by=user,
            certificate_issuer=certificate.get("issuer", ""),
            certificate_number=certificate.get("number", ""),
            **(uncertainties or {}),
        )
        if certificate_file is not None:
            stored = _stored("calibrator-certificates", certificate_file)
            configuration.certificate_file_name = certificate_file.name
            configuration.certificate_stored_as = stored["stored_as"]
            configuration.certificate_sha256 = stored["sha256"]
        configuration.full_clean()
        configuration.save()
        bulk_create_with_history([
            Collimator(
                configuration=configuration,
                bank=bank.name,
                azimuth_deg=bank.azimuth_deg,
                beta_nominal_deg=collimator.beta_nominal_deg,
                beta_deg=collimator.beta_deg,
            )
            for bank in parsed.banks
            for collimator in bank.collimators
        ], Collimator, default_user=user)
        events.record(EventKind.CONFIGURATION, user=user, obj=configuration, data={
            "calibrator": calibrator.serial, "file": file.name, "sha256": configuration.sha256,
            "calibrated_on": str(calibrated_on) if calibrated_on else None,
            "calibration_due": str(calibration_due) if calibration_due else None,
            **({"certificate": {"issuer": configuration.certificate_issuer,
                                "number": configuration.certificate_number,
                                "file": configuration.certificate_file_name,
                                "sha256": configuration.certificate_sha256}} if configuration.certificate_issuer
               or configuration.certificate_number or certificate_file else {})})
        _store_files([(file, configuration)])
        # saved again with its collimators, which a bulk insert announces to nobody: its seal holds them too
        configuration._related_inserted = True  # the check before this save expects its collimators to differ
        configuration.save(update_fields=["calibrator"])
        if certificate_file is not None:
            storage.put(configuration.certificate_stored_as, certificate_file.content, configuration.certificate_sha256)
    return configuration


# Below the request's own limit (MAX_REQUEST_BYTES, 16 MB), so that the refusal names the file.
MAX_EQUIPMENT_CERTIFICATE_BYTES = 15 * 1024 * 1024
# The formats a certificate's file may be, told by its content (never by the name), each with the extension it
# downloads under: a file must begin with its format's header and end with its format's end, so that a page
# or a program with a format's magic bytes inside it is not taken for a certificate.
CERTIFICATE_TYPES = "a PDF, or a scan as PNG, JPEG or TIFF"
_PDF_HEADER = re.compile(rb"%PDF-[12]\.\d")
_PNG_START, _PNG_END = b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", b"\x00\x00\x00\x00IEND\xaeB`\x82"


def certificate_file_type(content: bytes) -> str:
    """The format of a certificate's file by its content ("pdf", "png", "jpg", "tif"), "" when none of them:
    a PDF begins with its header and holds its end-of-file marker in its last KiB (an incremental update
    after it is still a PDF); a PNG begins with its signature and header chunk and ends with its end chunk;
    a JPEG begins with a start-of-image marker and ends with its end-of-image marker; a TIFF begins with its
    byte order, its magic number and a first directory inside the file."""
    if _PDF_HEADER.match(content) and b"%%EOF" in content[-1024:]:
        return "pdf"
    if content.startswith(_PNG_START) and content.endswith(_PNG_END):
        return "png"
    if content.startswith(b"\xff\xd8\xff") and content.rstrip(b"\x00\r\n").endswith(b"\xff\xd9"):
        return "jpg"
    for order, magic in (("little", b"II*\x00"), ("big", b"MM\x00*")):
        if content.startswith(magic) and len(content) > 8 and 8 <= int.from_bytes(content[4:8], order) < len(content):
            return "tif"
    return ""


def certificate_file_problem(file: UploadedFile) -> str:
    """Why a certificate's file (a PDF or a scan, kept as received) is refused; "" when it is not."""
    if not file.content:
        return "the file is empty"
    if len(file.content) > MAX_EQUIPMENT_CERTIFICATE_BYTES:
        return f"the file is larger than {MAX_EQUIPMENT_CERTIFICATE_BYTES // 2**20} MB"
    if len(file.name) > MAX_FILE_NAME:
        return f"the file name is longer than {MAX_FILE_NAME} characters; rename it"
    if not certificate_file_type(file.content):
        return f"the file is not {CERTIFICATE_TYPES} (its content says so, whatever its name)"
    return ""


def equipment_certificate_create(*, equipment: Equipment, file: UploadedFile, fields: dict,
                                 user=None) -> EquipmentCertificate:
    """Record the calibration certificate of a comparator or thermometer, with its file as received (a PDF or
    a scan as PNG, JPEG or TIFF, told by its content) and what it states (``fields``: issuer, number,
    calibrated_on, calibration_due, traceability, and a comparator's repeatability_mm, scale_ppm,
    flatness_mm). Nothing is saved when a field is refused.

    Raises
    ------
    django.core.exceptions.ValidationError
        A field refused (by name), or the file empty, too large or of another format (``file``).
    """
    if problem := certificate_file_problem(file):
        raise ValidationError({"file": f"{file.name[:60]}: {problem}."})
    with transaction.atomic():
        record = EquipmentCertificate(equipment=equipment, file_name=file.name,
                                      **_stored("equipment", file), created_by=user, **fields)
        record.full_clean()
        record.save()
        events.record(EventKind.RECORD, user=user, obj=record, data={
            "action": "equipment certificate", "equipment": equipment.pk, "kind": equipment.kind,
            "number": record.number, "issuer": record.issuer, "calibrated_on": str(record.calibrated_on),
            "calibration_due": str(record.calibration_due), "file": record.file_name, "sha256": record.sha256,
            **{name: fields.get(name) for name in ("repeatability_mm", "scale_ppm", "flatness_mm")}})
        _store_files([(file, record)])
    return record


def rtables_upload(
    *,
    plate: Plate,
    files: list[UploadedFile],
    user=None,
    fit_min_deg: float = core.DEFAULT_FIT_MIN_DEG,
    cfl_criterion: str = core.DEFAULT_CFL_CRITERION,
) -> Reduction | None:
    """Store the r-tables (and the fiducial file) of a plate and reduce it when every diameter has one.

    A file whose header is ``point,x_mm,y_mm`` is the plate's fiducial file
    (at most one per upload); every other file is an r-table. All files are
    read and checked first, together with the plate's r-tables already on file
    for the other diameters; if any is refused, nothing is saved. A file for a
    diameter that already has an r-table supersedes it, and a fiducial file
    supersedes the plate's earlier one. A fiducial file alone reduces nothing:
    the Washer reduction does not use it (the adjustment does).

    Returns
    -------
    Reduction or None
        The new reduction, or None while a diameter still lacks an r-table.

    Raises
    ------
    UploadRejected
        With every error found (file, line, reason).
    """
    check_editable(plate.calibration)
    configuration = plate.calibration.configuration
    calibrator = core_calibrator(configuration)
    parsed, fiducials, errors = [], [], []
    for file in files:
        if (error := _name_error(file, core.RTableError)) is not None:
            errors.append(error)
            continue
        try:
            read = core.read_plate_file(file.content, calibrator, name=file.name)
        except core.ReductionInputError as error:
            errors.append(error)
            continue
        (fiducials if isinstance(read, core.FiducialFile) else parsed).append((file, read))
    for file, _ in fiducials[1:]:
        errors.append(core.FiducialError(file.name, 1, f"a second fiducial file in this upload (the first is "
                                                       f"{fiducials[0][0].name}); a plate has one"))
    seen = {}
    for file, table in parsed:
        if table.banks in seen:
            errors.append(core.RTableError(
                file.name, table.header_line,
                f"a second r-table for diameter {table.diameter_name} in this upload "
                f"(the first is {seen[table.banks]})",
            ))
        seen.setdefault(table.banks, file.name)
    if errors:
        raise UploadRejected(errors)

    with transaction.atomic():
        # Lock the calibration and look again: a submission may have come in meanwhile.
        check_editable(Calibration.objects.select_for_update().get(pk=plate.calibration_id))
        previous = {rtable.diameter: rtable for rtable in active_rtables(plate).select_for_update()}
        # A file identical to the active one of its diameter (or the plate's fiducial file) changes nothing:
        # it is not stored again, and supersedes nothing.
        fiducial_now = active_fiducial_file(plate)
        same = [file for file, table in parsed if getattr(previous.get(table.diameter_name), "sha256", None)
                == _sha256(file)]
        same += [file for file, _ in fiducials if getattr(fiducial_now, "sha256", None) == _sha256(file)]
        parsed = [pair for pair in parsed if pair[0] not in same]
        fiducials = [pair for pair in fiducials if pair[0] not in same]
        if same and not parsed and not fiducials:
            raise NothingChanged([file.name for file in same])
        now = timezone.now()
        just_read = {}  # the files of this upload, already read: not read again to reduce
        new_files = []
        for file, table in parsed:
            old = _superseded(previous.get(table.diameter_name), now)
            rtable = RTable(
                plate=plate,
                diameter=table.diameter_name,
                file_name=file.name,
                **_stored("rtables", file),
                uploaded_by=user,
                supersedes=old,
            )
            rtable.full_clean(exclude=["supersedes"])
            rtable.save()
            new_files.append((file, rtable))
            just_read[rtable.pk] = table
            remember_rtable(rtable, calibrator, table)  # read once: no page reads the file again
            events.record(EventKind.UPLOAD, user=user, obj=rtable, data={
                "plate": plate.pk, "diameter": rtable.diameter, "file": rtable.file_name, "sha256": rtable.sha256,
                "supersedes": old.pk if old else None,
            })
            bulk_create_with_history([
                Measurement(rtable=rtable, bank=bank, beta_nominal_deg=beta, r_mm=r_mm, line=line)
                for bank, r_values, lines in (
                    (table.banks[0], table.r_first_mm, table.lines_first),
                    (table.banks[1], table.r_second_mm, table.lines_second),
                )
                for beta, r_mm, line in zip(table.beta_nominal_deg, r_values, lines)
            ], Measurement, default_user=user)
            rtable._related_inserted = True  # its seal holds its measurements, inserted in bulk after it
            rtable.save_without_historical_record(update_fields=["sha256"])
        for file, _ in fiducials:
            new_files.append((file, _fiducial_file_store(plate=plate, file=file, user=user, now=now)))
        stored = list(active_rtables(plate))
        reduction = None
        if parsed and {r.diameter for r in stored} == {"-".join(d) for d in calibrator.diameters}:
            # Raises UploadRejected for a combination the core refuses, which
            # rolls back the r-tables saved above (and no file was written).
            reduction = _reduce(
                plate=plate, calibrator=calibrator, rtables=stored, user=user, already_read=just_read,
                fit_min_deg=fit_min_deg, cfl_criterion=cfl_criterion,
            )
        _store_files(new_files)
        return reduction


def _superseded(old: PlateFile | None, now) -> PlateFile | None:
    """Mark a plate's active file superseded (a status, recorded in its history; its bytes never change)."""
    if old is not None:
        old.superseded_at = now
        old.save(update_fields=["superseded_at"])
    return old


def _fiducial_file_store(*, plate, file, user, now) -> FiducialFile:
    old = _superseded(active_fiducial_file(plate), now)
    record = FiducialFile(plate=plate, file_name=file.name, **_stored("fiducials", file), uploaded_by=user,
                          supersedes=old)
    record.full_clean(exclude=["supersedes"])
    record.save()
    events.record(EventKind.UPLOAD, user=user, obj=record, data={
        "plate": plate.pk, "fiducials": True, "file": record.file_name, "sha256": record.sha256,
        "supersedes": old.pk if old else None,
    })
    return record


def plate_reduce(
    *,
    plate: Plate,
    user=None,
    fit_min_deg: float = core.DEFAULT_FIT_MIN_DEG,
    cfl_criterion: str = core.DEFAULT_CFL_CRITERION,
) -> Reduction:
    """Reduce a plate again from its stored r-tables; the earlier reductions stay.

    Raises
    ------
    UploadRejected
        A diameter lacks an r-table, or the parameters leave too few fit angles.
    """
    configuration = plate.calibration.configuration
    with transaction.atomic():
        check_editable(Calibration.objects.select_for_update().get(pk=plate.calibration_id))
        return _reduce(
            plate=plate, calibrator=core_calibrator(configuration), rtables=list(active_rtables(plate)),
            user=user, fit_min_deg=fit_min_deg, cfl_criterion=cfl_criterion,
        )


def _reduce(*, plate, calibrator, rtables, user, fit_min_deg, cfl_criterion, already_read=None) -> Reduction:
    try:
        already_read = already_read or {}
        tables = [already_read.get(rtable.pk) or core_rtable(rtable, calibrator) for rtable in rtables]
        result = core.reduce_plate(
            calibrator, tables,
            orientation_deg=plate.orientation_deg, fit_min_deg=fit_min_deg, cfl_criterion=cfl_criterion,
        )
    except core.ReductionInputError as error:
        raise UploadRejected([error]) from None
    reduction = Reduction(
        plate=plate,
        configuration=plate.calibration.configuration,
        orientation_deg=plate.orientation_deg,
        fit_min_deg=fit_min_deg,
        cfl_criterion=cfl_criterion,
        reducer_version=core.REDUCER_VERSION,
        result=result.to_dict(),
        efl_mm=result.efl_mm,
        cfl_mm=result.cfl_mm,
        epsilon_deg=result.epsilon_deg,
        point_of_symmetry_x_mm=result.point_of_symmetry_mm[0],
        point_of_symmetry_y_mm=result.point_of_symmetry_mm[1],
        created_by=user,
    )
    reduction.full_clean()
    reduction.save()
    reduction.rtables.set(rtables)
    events.record(EventKind.REDUCTION, user=user, obj=reduction, data={
        "plate": plate.pk, "rtables": [r.pk for r in rtables], "fit_min_deg": fit_min_deg,
        "cfl_criterion": cfl_criterion, "cfl_mm": reduction.cfl_mm, "reducer_version": reduction.reducer_version,
    })
    return reduction


def plate_create(*, calibration: Calibration, label: str, orientation_deg: float = 0.0, notes: str = "",
                 user=None) -> Plate:
    with transaction.atomic():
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


def calibrator_create(*, fields: dict, user=None, file: UploadedFile | None = None, traceability: str = "",
                      calibrated_on=None, calibration_due=None, certificate: dict | None = None,
                      through: str = "") -> Calibrator:
    """A new calibrator; with ``file``, its first configuration in the same transaction.

    Raises
    ------
    UploadRejected
        The calibrator file is refused; neither the calibrator nor its configuration is saved.
    """
    with transaction.atomic():
        calibrator = record_create(model=Calibrator, fields=fields, user=user, through=through)
        if file is not None:
            calibrator_configuration_create(calibrator=calibrator, file=file, user=user, traceability=traceability,
                                            calibrated_on=calibrated_on, calibration_due=calibration_due,
                                            certificate=certificate)
    return calibrator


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


def token_issue(*, user, address: str = "") -> tuple[ApiToken, str]:
    """A new API token of the user (one per device that asks) and its key, shown once; the login in the
    audit log, with the token's prefix."""
    from calibration.throttling import remember_address

    with transaction.atomic():
        token, key = new_token(user)
        remember_address(user.get_username(), address)
        events.record(EventKind.LOGIN, user=user, data={"via": "api-token", "address": address,
                                                        "token": token.prefix})
    return token, key


def token_revoke(*, token: ApiToken, user) -> None:
    with transaction.atomic():
        prefix = token.prefix
        token.delete()
        events.record(EventKind.LOGOUT, user=user, data={"via": "api-token", "token": prefix})


def certified_evaluation(*, calibration: Calibration) -> CertifiedEvaluation:
    """The stored adjustment of the calibration's plates as they are now, evaluated and
    stored on first use (submission, acceptance and issue call it; the certificate points to it).

    Raises
    ------
    NotCertifiable
        No plates, a plate without a reduction, a plate reduced on another
        configuration than the calibration's, or plates the adjustment refuses.
    """
    plates, inputs, key_material, key = evaluation_inputs(calibration)
    stored = stored_evaluation(calibration, key)
    if stored is not None:
        return stored
    result = adjusted_figures(calibration, plates, inputs)
    try:
        with transaction.atomic():
            return CertifiedEvaluation.objects.create(calibration=calibration, inputs_key=key,
                                                      inputs=key_material, result=result)
    except IntegrityError:  # evaluated at the same moment elsewhere: the same inputs give the same result
        return CertifiedEvaluation.objects.get(calibration=calibration, inputs_key=key)


def account_create(*, username: str, roles: tuple[str, ...] = (), password: str | None = None, email: str = "",
                   first_name: str = "", last_name: str = "", title: str = "", user=None) -> User:
    """A lab account with its roles (groups) and, for a signatory, the title their certificates print;
    without ``password`` none is usable until one is chosen. ``user`` invites it (None: the command line); the
    work of its roles is granted by ``user`` and holds once a second administrator confirms it."""
    with transaction.atomic():
        account = User.objects.create_user(username, email=email, password=password, first_name=first_name,
                                           last_name=last_name)
        if title or user is not None:
            StaffProfile.objects.create(user=account, title=title, invited_by=user)
        if password is None:
            account.set_unusable_password()
            account.save(update_fields=["password"])
        account.groups.add(*(Group.objects.get_or_create(name=role)[0] for role in roles))
        _authorise_roles(account, roles, (), user)
        events.record(EventKind.RECORD, user=user, obj=account, data={
            "action": "created", "username": username, "roles": list(roles)})
    return account


class AccountRefused(Exception):
    """A change to an account or an authorisation that the rules refuse (the message says which and why)."""


class LastOfItsKind(AccountRefused):
    """The change would leave nobody authorised for a kind of work: it is made only when confirmed."""

    def __init__(self, works: list[str]):
        self.works = works
        names = " and ".join(abilities.WORK_NAMES[work] for work in works)
        super().__init__(f"After this change nobody may {names}: no active colleague would hold an authorisation "
                         "in force for it.")


def _needs_confirmation(work: str, user) -> bool:
    """Four eyes: a grant holds once a second administrator confirms it. Not a grant from the command line
    (``user`` None: the site's operator), nor the first administrator's, granted by the site's superuser when
    the laboratory has none in force."""
    if user is None:
        return False
    return not (user.is_superuser and work == Authorisation.Work.ADMINISTER and not holders(work).exists())


def _grant(account: User, work: str, valid_from, valid_until, user) -> Authorisation:
    record = Authorisation(user=account, work=work, valid_from=valid_from, valid_until=valid_until,
                           granted_by=user if user is not None and user.pk != account.pk else None,
                           awaiting_confirmation=_needs_confirmation(work, user))
    record.full_clean()
    record.save()
    return record


def authorisation_grant(*, account: User, work: str, valid_from, valid_until=None, user) -> Authorisation:
    """Authorise ``account`` for ``work`` from ``valid_from`` until ``valid_until`` (the last day; None: until
    revoked), granted by ``user``: a lab administrator, never for themselves. It holds once a second
    administrator confirms it (``authorisation_confirm``). An audit event.

    Raises
    ------
    AccountRefused
        A grant to oneself, by someone who is not a lab administrator, or to a customer's account.
    django.core.exceptions.ValidationError
        The dates or the work refused (by field).
    """
    if account.pk == user.pk:
        raise AccountRefused("Nobody authorises themselves: another lab administrator grants your authorisation.")
    if not abilities.may(user, "accounts"):
        raise AccountRefused("Only a lab administrator grants authorisations.")
    if hasattr(account, "membership"):
        raise AccountRefused("A customer's account does no work of the laboratory.")
    today = timezone.localdate()
    if valid_from is not None and valid_from < today:  # an authorisation is no record of the past
        raise ValidationError({"valid_from": f"An authorisation starts on the day it is granted or later, not "
                                             f"before ({valid_from:%Y-%m-%d} is before today, {today:%Y-%m-%d})."})
    with transaction.atomic():
        record = _grant(account, work, valid_from, valid_until, user)
        events.record(EventKind.RECORD, user=user, obj=record, data={
            "action": "authorised", "username": account.username, "work": work, "valid_from": str(valid_from),
            "valid_until": str(valid_until) if valid_until else None,
            "awaiting_confirmation": record.awaiting_confirmation})
    return record


def _invitation_line(account) -> set[int]:
    """The ids of who invited ``account``, who invited them, and so on (the site's superusers end a line)."""
    line, seen = set(), account
    while seen is not None and not seen.is_superuser:
        profile = StaffProfile.objects.filter(user=seen).select_related("invited_by").first()
        seen = profile.invited_by if profile is not None else None
        if seen is None or seen.pk in line:
            break
        line.add(seen.pk)
    return line


def confirmation_refused(record: Authorisation, user) -> str:
    """Why ``user`` may not confirm the grant ``record`` ("" when they may). The confirmer is a second pair of
    eyes: an active lab administrator in force or the site's superuser, neither the grantee nor the grantor,
    and (a superuser apart) nobody either of them invited nor anyone who invited either of them, at any remove
    (an administrator's puppet accounts confirm nothing)."""
    if not record.awaiting_confirmation or record.revoked_on is not None:
        return "This grant awaits no confirmation."
    if not user.is_active or not (user.is_superuser or abilities.may(user, "accounts")):
        return "Only a lab administrator, or the site's superuser, confirms a grant."
    if user.pk == record.user_id:
        return "Nobody confirms their own authorisation."
    if user.pk == record.granted_by_id:
        return "The one who granted it does not confirm it: a second lab administrator does."
    if user.is_superuser:
        return ""
    mine = _invitation_line(user)
    for party in (record.user, record.granted_by):
        if party is not None and (party.pk in mine or user.pk in _invitation_line(party)):
            return (f"You and {party.username} are in one line of invitations: a lab administrator independent of "
                    "both the grantee and the grantor confirms it (in a laboratory with one, the site's superuser).")
    return ""


def authorisation_confirm(*, authorisation: Authorisation, user) -> Authorisation:
    """Confirm a grant awaiting it: from now it holds on its dates. An audit event.

    Raises
    ------
    AccountRefused
        ``confirmation_refused`` says why (the grant is not touched).
    """
    with transaction.atomic():
        record = Authorisation.objects.select_for_update().get(pk=authorisation.pk)
        problem = confirmation_refused(record, user)
        if problem:
            raise AccountRefused(problem)
        record.awaiting_confirmation, record.confirmed_by, record.confirmed_at = False, user, timezone.now()
        record.save(update_fields=["awaiting_confirmation", "confirmed_by", "confirmed_at"])
        events.record(EventKind.RECORD, user=user, obj=record, data={
            "action": "authorisation confirmed", "username": record.user.username, "work": record.work,
            "granted_by": record.granted_by.username if record.granted_by else None})
    _forget_roles(record.user)
    return record


def _forget_roles(account) -> None:
    if hasattr(account, "_lab_roles"):
        del account._lab_roles


def _refuse_unless_held(before: list[str], confirm_last: bool) -> None:
    """Inside the change's transaction, after it: refused (rolled back) when a kind of work held before it is
    held by nobody now, unless the administrator confirmed exactly that."""
    now_unheld = [work for work in unheld_works() if work not in before]
    if now_unheld and not confirm_last:
        raise LastOfItsKind(now_unheld)


def authorisation_revoke(*, authorisation: Authorisation, user, on=None, confirm_last: bool = False) -> Authorisation:
    """End an authorisation from ``on`` (default today: it no longer holds today); the record stays. A grant
    awaiting confirmation is withdrawn the same way.

    Raises
    ------
    LastOfItsKind
        Nobody would then hold that kind of work, and ``confirm_last`` is False (nothing changed).
    """
    if not abilities.may(user, "accounts"):
        raise AccountRefused("Only a lab administrator revokes authorisations.")
    on = on or timezone.localdate()
    with transaction.atomic():
        record = Authorisation.objects.select_for_update().get(pk=authorisation.pk)
        if record.revoked_on is not None and record.revoked_on <= on:
            return record
        if record.work == Authorisation.Work.ADMINISTER and record.user_id == user.pk:
            raise AccountRefused("You cannot revoke your own administration; ask another lab administrator.")
        unheld, had_administrator = unheld_works(), lasting_administrators().exists()
        _revoke(record, user, on)
        if had_administrator and not lasting_administrators().exists():
            raise AccountRefused("That would leave the laboratory without an active lab administrator: appoint "
                                 "another first.")
        _refuse_unless_held(unheld, confirm_last)
        events.record(EventKind.RECORD, user=user, obj=record, data={
            "action": "authorisation revoked", "username": record.user.username, "work": record.work,
            "revoked_on": str(on)})
    _forget_roles(record.user)
    return record


def _revoke(record: Authorisation, user, on) -> None:
    """It no longer holds from ``on``: a change of the record, kept in its history (and sealed)."""
    record.revoked_on, record.revoked_by = on, user
    record.save(update_fields=["revoked_on", "revoked_by"])


def _authorise_roles(account: User, added, removed, user) -> None:
    """A role given is its work granted from today by ``user`` (confirmed by a second administrator unless
    ``user`` is None, the command line); a role taken, its authorisations (and grants awaiting confirmation)
    revoked from today."""
    today = timezone.localdate()
    for role in added:
        if role in ROLE_WORK and not Authorisation.objects.filter(
                user=account, work=ROLE_WORK[role], revoked_on__isnull=True, valid_from__lte=today).filter(
                models.Q(valid_until__isnull=True) | models.Q(valid_until__gte=today)).exists():
            _grant(account, ROLE_WORK[role], today, None, user)
    for role in removed:
        if role in ROLE_WORK:
            for record in Authorisation.objects.filter(user=account, work=ROLE_WORK[role], revoked_on__isnull=True):
                _revoke(record, user, today)


def account_update(*, account: User, roles: tuple[str, ...], active: bool, user, title: str | None = None,
                   confirm_last: bool = False) -> User:
    """Give and take an account's staff roles, (de)activate it and, unless ``title`` is None, set the title
    its certificates print, in one transaction with its event. A role given is its work granted, holding once
    a second administrator confirms it.
    A deactivated account cannot log in and its API tokens are revoked; nothing of its work changes.
    Nobody takes the lab administrator role from themselves or deactivates themselves.

    Raises
    ------
    LastOfItsKind
        Nobody would then be authorised for a kind of work held before, and ``confirm_last`` is False.
    """
    unknown = set(roles) - set(STAFF_ROLES)
    if unknown:
        raise AccountRefused(f"Unknown role {sorted(unknown)[0]!r}; the roles are {', '.join(STAFF_ROLES)}.")
    if account.pk == user.pk and (LAB_ADMIN not in roles or not active):
        raise AccountRefused("You cannot take the lab administrator role from yourself or deactivate yourself; "
                             "ask another lab administrator.")
    # ISO/IEC 17025 6.2: nobody authorises themselves; a lab administrator gives roles to others only
    held = set(account.groups.filter(name__in=STAFF_ROLES).values_list("name", flat=True))
    if account.pk == user.pk and set(roles) - held:
        raise AccountRefused(f"You cannot give yourself the role {sorted(set(roles) - held)[0]}; "
                             "another lab administrator authorises you.")
    if account.is_superuser and not user.is_superuser:
        raise AccountRefused("That account is a superuser's, above a lab administrator's: it is not changed here.")
    if title is not None:
        title = " ".join(title.split())
        if len(title) > StaffProfile._meta.get_field("title").max_length:
            raise AccountRefused("A title has at most 100 characters.")
    with transaction.atomic():
        # One change of accounts at a time (the lab administrators' group row is the lock): two administrators
        # removing each other at once are served one after the other, and the second is refused below.
        Group.objects.get_or_create(name=LAB_ADMIN)
        Group.objects.select_for_update().get(name=LAB_ADMIN)
        administrators = holders(Authorisation.Work.ADMINISTER)
        if not user.is_superuser and not administrators.filter(pk=user.pk).exists():
            raise AccountRefused("You are no longer an active lab administrator: nothing was changed.")
        had_administrator, unheld = lasting_administrators().exists(), unheld_works()
        account = User.objects.select_for_update().get(pk=account.pk)
        before = sorted(account.groups.filter(name__in=STAFF_ROLES).values_list("name", flat=True))
        profile = StaffProfile.objects.filter(user=account).first()
        if (set(before) == set(roles) and account.is_active == active
                and (title is None or title == (profile.title if profile else ""))):
            raise AccountUnchanged(f"Nothing changed: the account {account.username} is as it was.")
        account.groups.remove(*Group.objects.filter(name__in=set(STAFF_ROLES) - set(roles)))
        account.groups.add(*(Group.objects.get_or_create(name=role)[0] for role in roles))
        _authorise_roles(account, set(roles) - set(before), set(before) - set(roles), user)
        was_active = account.is_active
        if was_active != active:
            account.is_active = active
            account.save(update_fields=["is_active"])
        if not active:
            ApiToken.objects.filter(user=account).delete()
        profile = StaffProfile.objects.filter(user=account).first()
        was_title = profile.title if profile else ""
        title = was_title if title is None else title
        if title != was_title:
            StaffProfile.objects.update_or_create(user=account, defaults={"title": title})
        if had_administrator and not lasting_administrators().exists():
            raise AccountRefused(f"That would leave the laboratory without an active lab administrator: "
                                 f"{account.username} stays one until another is appointed.")
        _refuse_unless_held(unheld, confirm_last)
        _forget_roles(account)
        events.record(EventKind.RECORD, user=user, obj=account, data={
            "action": "account changed", "username": account.username, "roles": [before, sorted(roles)],
            "active": [was_active, active], **({"title": [was_title, title]} if title != was_title else {})})
    return account
