"""Writes of the equipment records (equipment/models.py): calibrators, their configurations from a calibrator
file, the certificates of comparators and thermometers. Here, not in equipment/, because they follow the
records' rules (who may edit, an item used by a calibration keeps its kind)."""

import re

from django.core.exceptions import ValidationError
from django.db import transaction
from simple_history.utils import bulk_create_with_history

from calibration import reduction as core
from calibration.services.files import (
    MAX_FILE_NAME,
    UploadedFile,
    UploadRejected,
    name_error,
    store_files,
    stored_fields,
)
from calibration.services.records import record_create
from common import events, storage
from common.events import EventKind
from equipment.models import Calibrator, CalibratorConfiguration, Collimator, Equipment, EquipmentCertificate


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
    if (error := name_error(file, core.CalibratorError)) is not None:
        raise UploadRejected([error])
    try:
        parsed = core.read_calibrator(file.content, name=file.name)
    except core.CalibratorError as error:
        raise UploadRejected([error]) from None
    with transaction.atomic():
        configuration = CalibratorConfiguration(
            calibrator=calibrator,
            file_name=file.name,
            **stored_fields("calibrators", file),
            traceability=traceability,
            calibrated_on=calibrated_on,
            calibration_due=calibration_due,
            created_by=user,
            certificate_issuer=certificate.get("issuer", ""),
            certificate_number=certificate.get("number", ""),
            **(uncertainties or {}),
        )
        if certificate_file is not None:
            stored = stored_fields("calibrator-certificates", certificate_file)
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
        store_files([(file, configuration)])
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
    with transaction.atomic(durable=True):
        record = EquipmentCertificate(equipment=equipment, file_name=file.name,
                                      **stored_fields("equipment", file), created_by=user, **fields)
        record.full_clean()
        record.save()
        events.record(EventKind.RECORD, user=user, obj=record, data={
            "action": "equipment certificate", "equipment": equipment.pk, "kind": equipment.kind,
            "number": record.number, "issuer": record.issuer, "calibrated_on": str(record.calibrated_on),
            "calibration_due": str(record.calibration_due), "file": record.file_name, "sha256": record.sha256,
            **{name: fields.get(name) for name in ("repeatability_mm", "scale_ppm", "flatness_mm")}})
        store_files([(file, record)])
    return record


def calibrator_create(*, fields: dict, user=None, file: UploadedFile | None = None, traceability: str = "",
                      calibrated_on=None, calibration_due=None, certificate: dict | None = None,
                      through: str = "") -> Calibrator:
    """A new calibrator; with ``file``, its first configuration in the same transaction.

    Raises
    ------
    UploadRejected
        The calibrator file is refused; neither the calibrator nor its configuration is saved.
    """
    with transaction.atomic(durable=True):
        calibrator = record_create(model=Calibrator, fields=fields, user=user, through=through)
        if file is not None:
            calibrator_configuration_create(calibrator=calibrator, file=file, user=user, traceability=traceability,
                                            calibrated_on=calibrated_on, calibration_due=calibration_due,
                                            certificate=certificate)
    return calibrator
