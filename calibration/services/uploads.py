"""Uploads and reductions: a plate's r-tables and fiducial file, checked, stored as received and reduced."""


from django.db import transaction
from django.utils import timezone
from simple_history.utils import bulk_create_with_history

from calibration import reduction as core
from calibration.models import Calibration, FiducialFile, Measurement, Plate, PlateFile, Reduction, RTable
from calibration.selectors import active_fiducial_file, active_rtables, core_calibrator, core_rtable, remember_rtable
from calibration.services.files import (
    NothingChanged,
    UploadedFile,
    UploadRejected,
    name_error,
    sha256_of,
    store_files,
    stored_fields,
)
from calibration.services.records import check_editable
from common import events
from common.events import EventKind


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
        if (error := name_error(file, core.RTableError)) is not None:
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

    with transaction.atomic(durable=True):
        # Lock the calibration and look again: a submission may have come in meanwhile.
        check_editable(Calibration.objects.select_for_update().get(pk=plate.calibration_id))
        previous = {rtable.diameter: rtable for rtable in active_rtables(plate).select_for_update()}
        # A file identical to the active one of its diameter (or the plate's fiducial file) changes nothing:
        # it is not stored again, and supersedes nothing.
        fiducial_now = active_fiducial_file(plate)
        same = [file for file, table in parsed if getattr(previous.get(table.diameter_name), "sha256", None)
                == sha256_of(file)]
        same += [file for file, _ in fiducials if getattr(fiducial_now, "sha256", None) == sha256_of(file)]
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
                **stored_fields("rtables", file),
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
        store_files(new_files)
        return reduction


def _superseded(old: PlateFile | None, now) -> PlateFile | None:
    """Mark a plate's active file superseded (a status, recorded in its history; its bytes never change)."""
    if old is not None:
        old.superseded_at = now
        old.save(update_fields=["superseded_at"])
    return old


def _fiducial_file_store(*, plate, file, user, now) -> FiducialFile:
    old = _superseded(active_fiducial_file(plate), now)
    record = FiducialFile(plate=plate, file_name=file.name, **stored_fields("fiducials", file), uploaded_by=user,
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
    with transaction.atomic(durable=True):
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
