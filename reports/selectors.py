"""Reads of certificates, scoped: a customer only ever reaches their own issued ones."""

from dataclasses import dataclass, field
from pathlib import Path

from django.http import Http404

from calibration.models import REVISION_FIELDS, Camera
from calibration.reduction.camera_model import FORMATS, CertifiedLens, Fit, fit_camera_model
from calibration.selectors import format_size_mm
from common.numbers import fixed
from reports.dcc import file_name as dcc_file_name
from reports.models import Certificate, WorkflowEvent
from reports.signing import DCC_FILE_NAME


def issued_certificates(*, customer=None, camera=None):
    queryset = Certificate.objects.select_related("calibration", "signatory")
    if customer is not None:
        queryset = queryset.filter(customer=customer)  # the customer it was issued to, never the camera's now
    if camera is not None:
        queryset = queryset.filter(calibration__camera=camera)
    return queryset.order_by("-issued_at", "number", "revision")


def customer_cameras(customer):
    return Camera.objects.filter(customer=customer).order_by("make", "model", "serial")


def certificate_revision(number: str, revision=None, *, customer=None) -> Certificate:
    """One revision (default: the current one) of a certificate; 404 when out of reach."""
    queryset = Certificate.objects.filter(number=number)
    if customer is not None:
        queryset = queryset.filter(customer=customer)
    if revision in (None, ""):
        queryset = queryset.filter(superseded_at__isnull=True)
    else:
        try:
            queryset = queryset.filter(revision=int(revision))
        except ValueError:
            raise Http404("No such revision") from None
    certificate = queryset.first()
    if certificate is None:
        raise Http404("No such certificate")
    return certificate


def calibration_certificates(calibration):
    return calibration.certificates.select_related("signatory").order_by("number", "revision")


def camera_model(certificate: Certificate, target: str, pixel_mm) -> Fit:
    """The certificate's camera model fitted for the customer's software, from what it certifies and the
    camera's format as it states it. ValueError says why there is none (format, pixel size, fiducials)."""
    if target not in FORMATS:
        raise ValueError(f"unknown format {target!r}; expected one of {', '.join(FORMATS)}")
    try:
        pixel = float(pixel_mm)
    except (TypeError, ValueError):
        raise ValueError(f"pixel_mm must be a number in mm (e.g. 0.012 for 12 um pixels); got {pixel_mm!r}") from None
    lens = certified_lens(certificate)
    return fit_camera_model(lens, target, pixel, source=f"certificate {certificate.number} "
                                                        f"revision {certificate.revision}")


def certified_lens(certificate: Certificate) -> CertifiedLens:
    """The lens a certificate certifies, in its stated format; ValueError says why there is none."""
    if certificate.certified is None:
        raise ValueError("this certificate predates the calibration adjustment: it certifies no camera model")
    stated = certificate.snapshot.get("camera", {}).get("format", "")
    size = format_size_mm(stated)
    if size is None:
        raise NoFormat("the certificate states no image format (the camera's record had " +
                       (f"“{stated}”, not a width x height in mm," if stated.strip() else "none") +
                       " when it was issued), and a camera model needs the image's size: enter the format on the "
                       "camera and issue an administrative amendment")
    return CertifiedLens.from_document(certificate.certified.result, width_mm=size[0], height_mm=size[1])


class NoFormat(ValueError):
    """A certificate that states no camera format: its camera model has no image size."""


def camera_model_unavailable(certificate: Certificate, *, for_customer: bool = False) -> str:
    """Why the certificate gives no camera model ("" when it does): shown instead of a form that would fail;
    to a customer in their words (what the laboratory can do, not what the staff would)."""
    try:
        certified_lens(certificate)
    except NoFormat as reason:
        if for_customer:
            return ("the certificate does not state your camera's image format (width x height), which a camera "
                    "model needs; the laboratory can state it in an amendment of the certificate")
        return str(reason)
    except ValueError as reason:
        return str(reason)
    return ""


def camera_model_name(certificate: Certificate, target: str) -> str:
    return f"{certificate.number}-rev{certificate.revision}-{FORMATS[target].file_name}"


# The workflow's events that answer (or supersede) a request for a decision on the model check.
_ANSWERS = (WorkflowEvent.Kind.DECIDED, WorkflowEvent.Kind.SUBMITTED, WorkflowEvent.Kind.RETURNED,
            WorkflowEvent.Kind.ACCEPTED)


def open_decision_request(events_newest_first):
    """The request for a decision on a calibration's failed model check that no decision (nor a later step of
    the workflow) has answered yet, from its workflow events newest first; None when there is none."""
    for event in events_newest_first:
        if event.kind == WorkflowEvent.Kind.DECISION_REQUESTED:
            return event
        if event.kind in _ANSWERS:
            return None
    return None


def revised_certificate(calibration) -> Certificate | None:
    """The current certificate a revision corrects (None for a calibration that revises nothing)."""
    if calibration.revises_id is None:
        return None
    return Certificate.objects.filter(calibration=calibration.revises_id, superseded_at__isnull=True).first()


def _figures(document: dict | None) -> dict[str, tuple[str, float, str]]:
    """The headline figures of a certified document, by name: (label, value, unit)."""
    if not document:
        return {}
    found = {"cfl": ("CFL", document["cfl_mm"]["value"], "mm"),
             "U-cfl": ("U(CFL), 95 %", document["cfl_mm"]["expanded_uncertainty"], "mm"),  # as Results: mm
             "f": ("Principal distance", document["principal_distance_mm"]["value"], "mm"),
             "sigma0": ("σ̂₀ of the adjustment", document["model_check"]["sigma0"], "")}
    fiducials = document.get("fiducials") or {}
    frames = [("PoS", "point of symmetry from the PPA", document.get("point_of_symmetry_mm"))]
    frames += [(label, "fiducial frame", fiducials.get(key)) for label, key in
               (("PPA", "ppa_mm"), ("PoS", "point_of_symmetry_mm"))]
    for label, frame, point in frames:
        for axis in "xy" if point else ():
            found[f"{label}-{frame}-{axis}"] = (f"{label} {axis} ({frame})", point[axis]["value"], "mm")
    for row in document.get("distortion_at_angles") or document["distortion"]:
        found[f"d{row['beta_deg']:g}"] = (f"Distortion at {row['beta_deg']:g}°", row["mm"]["value"] * 1000.0, "µm")
    return found


def _files(calibration) -> dict[tuple[str, str], tuple[str, str]]:
    """The active files of a calibration's plates: (plate, diameter or "fiducials") -> (name, SHA-256)."""
    found = {}
    for plate in calibration.plates.prefetch_related("rtables", "fiducial_files"):
        for record in plate.rtables.all():
            if record.superseded_at is None:
                found[(plate.label, record.diameter)] = (record.file_name, record.sha256)
        for record in plate.fiducial_files.all():
            if record.superseded_at is None:
                found[(plate.label, "fiducials")] = (record.file_name, record.sha256)
    return found


def amendment_changes(amends: Certificate, calibration, document: dict | None) -> dict:
    """What an amendment changes: nothing of the results when it is issued from the same calibration (an
    administrative amendment); for a revision, every headline figure old -> new and every file replaced,
    added or removed (by plate and diameter, compared by SHA-256)."""
    if amends.calibration_id == calibration.pk:
        return {"administrative": True, "figures": [], "files": []}
    old = _figures(amends.certified.result if amends.certified else None)
    new = _figures(document)
    figures = []
    for key in list(new) + [key for key in old if key not in new]:
        label, _, unit = new.get(key) or old[key]
        row = change_row(key, label, unit, old[key][1] if key in old else None, new[key][1] if key in new else None)
        if row is not None:
            figures.append(row)
    before, after = _files(amends.calibration), _files(calibration)
    files = []
    for key in sorted(set(before) | set(after)):
        was, now = before.get(key), after.get(key)
        if was != now:
            files.append({"plate": key[0], "what": key[1], "old": was[0] if was else None,
                          "new": now[0] if now else None,
                          "old_sha256": was[1] if was else "", "new_sha256": now[1] if now else ""})
    conditions = _condition_changes(amends.calibration, calibration)
    return {"administrative": False, "figures": figures, "files": files, "conditions": conditions,
            "finer": any(row["finer"] for row in figures), "summary": _change_summary(figures, files, conditions)}


# The digits the certificate prints a figure to, by unit, and those its change is printed to (in µm for a
# figure in mm: a change of a focal length is a few micrometres)
_PRINTED = {"mm": 3, "µm": 1, "": 2}


def change_row(key, label, unit, was, now) -> dict | None:
    """One figure of the change table, in the certificate's own digits (reduction_format): the values as the
    certificate prints them and their change as the difference of the printed values (so that the row's
    arithmetic holds as read), in µm for a figure in mm. A figure in mm takes one digit more (``finer``) where
    its printed values would read alike though it moved; None when it did not move at the digits printed."""
    places = _PRINTED.get(unit, 2)
    change_unit = "µm" if unit == "mm" else unit
    if was is None or now is None:
        return {"key": key, "label": label, "unit": unit, "old": was, "new": now, "change": None, "finer": False,
                "old_text": "not stated" if was is None else fixed(was, places),
                "new_text": "not stated" if now is None else fixed(now, places), "change_text": ""}
    # a figure in mm may take one more digit (its change is printed at 0.1 µm anyway); others are listed as
    # they print
    for shown in ((places, places + 1) if unit == "mm" else (places,)):
        old, new = round(was, shown), round(now, shown)
        if old != new:
            break
    else:
        return None
    if unit == "mm":  # a focal length or a position moves by micrometres
        change, change_places = (new - old) * 1000.0, shown - 3
    else:
        change, change_places = new - old, shown
    return {"key": key, "label": label, "unit": unit, "old": was, "new": now, "change": now - was,
            "finer": shown > places, "old_text": fixed(was, shown), "new_text": fixed(now, shown),
            "change_text": _signed(change, change_places) + (f" {change_unit}" if change_unit else "")}


def _signed(value: float, places: int) -> str:
    return ("+" if round(value, places) > 0 else "") + fixed(value, places)


def _change_summary(figures, files, conditions) -> list[str]:
    """What an amendment changes, in a line for page 1: the files, the conditions, the CFL (and how many other
    figures moved); the table on page 2 gives each."""
    found = [f"plate {f['plate']} {'fiducial file' if f['what'] == 'fiducials' else 'r-table ' + f['what']} "
             f"{'added' if f['old'] is None else 'removed' if f['new'] is None else 'replaced'}" for f in files]
    found += [f"{c['label']} {c['old'] if c['old'] not in (None, '') else 'not given'} → "
              f"{c['new'] if c['new'] not in (None, '') else 'not given'}" for c in conditions]
    cfl = next((row for row in figures if row["key"] == "cfl"), None)
    found.append(f"CFL {cfl['change_text']}" if cfl and cfl["change_text"] else
                 "CFL unchanged at the digits printed" if cfl is None else "CFL not stated before")
    others = len(figures) - (cfl is not None)
    if others:
        found.append(f"{others} other figure{'s' if others > 1 else ''} changed")
    return found


# A condition's name with its unit, where the field's own name ends in it
_CONDITION_LABELS = {"temperature_c": "Temperature (°C)", "fit_min_deg": "Fit angles from (°)",
                     "filter_wedge_arcsec": "Filter wedge (″)", "platen_flatness_um": "Platen flatness (µm)",
                     "cfl_criterion": "CFL criterion"}


def _condition_changes(old, new) -> list[dict]:
    found = []
    if old.camera_id != new.camera_id:  # a revision certifies the camera it names
        found.append({"label": "Camera", "old": str(old.camera), "new": str(new.camera)})
    for name in REVISION_FIELDS:
        if name in ("camera", "configuration", "resolving_power") or getattr(old, name) == getattr(new, name):
            continue
        found.append({"label": _CONDITION_LABELS.get(name) or new._meta.get_field(name).verbose_name.capitalize(),
                      "old": getattr(old, name), "new": getattr(new, name)})
    if old.configuration_id != new.configuration_id:
        found.append({"label": "Calibrator configuration", "old": old.configuration.file_name,
                      "new": new.configuration.file_name})
    if old.resolving_power != new.resolving_power:
        found.append({"label": "Resolving power readings", "old": len(old.resolving_power or []),
                      "new": len(new.resolving_power or [])})
    return found


@dataclass
class FileVerdict:
    """What the verify page and ``verify_certificate`` say of a file (reports/signing.py ``examine``)."""

    examination: object
    certificate: Certificate | None  # the issued revision the file is, by its bytes or its signed content
    byte_identical: bool
    genuine: bool
    summary: str
    lines: list[str] = field(default_factory=list)


def _issued_with(certificate, kind: str) -> list[str]:
    """The other file of an issued revision, by its SHA-256, so that either file checks the other: a PDF's DCC
    (attached to it, and named on its page 1), a DCC's PDF. Nothing for a revision issued before its DCC was
    kept."""
    if not certificate.dcc_sha256:
        return []
    if kind == "pdf":
        return [f"Its DCC: {dcc_file_name(certificate.number, certificate.revision)}, SHA-256 "
                f"{certificate.dcc_sha256} (attached to the PDF as {DCC_FILE_NAME})"]
    return [f"Issued with: the PDF of revision {certificate.revision} of {certificate.number}, SHA-256 "
            f"{certificate.sha256}"]


def examination_verdict(found, number: str = "") -> FileVerdict:
    """A file's examination against the issued revisions: the revision it is, and whether it is genuine
    (as a revision of ``number``, when the check is made on that number's page).

    Genuine means the bytes are those of a revision issued here, and its signature (if it has one) is ours
    and intact. A DCC whose signed content is an issued revision but whose bytes differ is not: what was
    added around the signed content (a comment, a reformatting) is not what was issued."""
    kind = {"pdf": "PDF", "dcc": "DCC"}.get(found.kind, "file")
    by_bytes = Certificate.objects.filter(**{"dcc_sha256" if found.kind == "dcc" else "sha256": found.sha256}
                                          ).first() if found.kind else None
    named = by_bytes  # else a DCC whose signed content (intact, ours) names an issued revision
    if named is None and found.kind == "dcc" and found.number and found.genuine_signature:
        named = Certificate.objects.filter(number=found.number, revision=found.revision).first()
    lines = [f"{'DCC (XML)' if found.kind == 'dcc' else kind}, SHA-256 {found.sha256}"]
    if found.signed:
        who = found.signer or "an unnamed signer"
        when = f" on {found.signed_at:%Y-%m-%d %H:%M:%S} UTC" if found.signed_at else ""
        if not found.intact:
            lines.append(f"Signature: broken; it names {who} as signer")
        else:
            trust = "trusted (it chains to the laboratory's root)" if found.trusted else "not trusted"
            lines.append(f"Signature: intact, {trust}; signed by {who}{when}")
            if found.timestamped_at:
                lines.append(f"Timestamp: {found.timestamped_at:%Y-%m-%d %H:%M:%S} UTC, by "
                             f"{found.timestamped_by or 'an unnamed authority'}; the signer's certificate is "
                             f"judged as it was then ({'XAdES' if found.kind == 'dcc' else 'PAdES'}-{found.level})")
            if found.kind == "pdf" and found.level in ("B-LT", "B-LTA"):
                lines.append("Revocation data: the status of its certificates when it was signed, in the file")
            if found.archived_at:
                lines.append(f"Document timestamp: {found.archived_at:%Y-%m-%d %H:%M:%S} UTC, over the whole file "
                             "with its revocation data")
    lines += [f"Problem: {problem}" for problem in found.problems]
    if by_bytes is not None:
        current = "current" if by_bytes.is_current else "superseded"
        lines.append(f"Issued: byte-identical to revision {by_bytes.revision} of {by_bytes.number} ({current})")
        lines += _issued_with(by_bytes, found.kind)
    elif named is not None:
        lines.append(f"Issued: its signed content is revision {named.revision} of {named.number}, but its bytes "
                     "are not those issued")
    else:
        lines.append("Issued: not a revision this laboratory issued")
    # genuine: the bytes of a revision issued here, its signature ours and intact (or none: a revision issued
    # before signatures)
    genuine = by_bytes is not None and not found.unchecked and (found.genuine_signature or not found.signed)
    if found.unchecked:
        summary = f"the {kind} could not be checked: {found.unchecked}"
    elif genuine and number and named.number != number:
        genuine, summary = False, f"the file is a revision of {named.number}, not of {number}"
    elif genuine:
        summary = f"revision {named.revision} of {named.number}"
        if not named.is_current:
            newest = Certificate.objects.filter(number=named.number).order_by("-revision").first()
            summary += f", superseded by revision {newest.revision}"
    elif found.signed and not found.intact:
        summary = f"the {kind}'s signature is broken: it was changed after it was signed"
    elif found.signed and not found.trusted and found.signer_out_of_date:
        summary = (f"the {kind}'s signer's certificate was not valid on the day it is judged at, and no trusted "
                   "timestamp vouches for the time of its signature")
    elif found.signed and not found.trusted:
        summary = f"the {kind} is not signed by this laboratory's key"
    elif named is not None:
        summary = (f"the signed content is revision {named.revision} of {named.number}; this file differs from "
                   "what was issued")
    else:
        summary = f"the {kind} is not a certificate this laboratory issued"
    return FileVerdict(examination=found, certificate=named, byte_identical=by_bytes is not None,
                       genuine=genuine, summary=summary, lines=lines)


DCC_DOCUMENTATION = Path(__file__).resolve().parent.parent / "docs" / "DCC.md"


def dcc_documentation() -> bytes:
    """docs/DCC.md, the laboratory's refTypes as the DCC's refTypeDefinitions link to them."""
    return DCC_DOCUMENTATION.read_bytes()
