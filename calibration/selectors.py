"""Reads: the queries of the pages and the core objects made from stored files.

List selectors fetch what their page shows in a fixed number of queries,
whatever the number of rows.
"""

import contextlib
import contextvars
import datetime
import hashlib
import re
from dataclasses import dataclass
from statistics import mean

from django.core.cache import caches
from django.db.models import CharField, Count, DateTimeField, OuterRef, Prefetch, Q, QuerySet, Subquery, Value
from django.db.models.functions import Concat, Trim

from calibration import reduction as core
from calibration.models import (
    CAMERA_FORMAT,
    Calibration,
    Camera,
    CertifiedEvaluation,
    Customer,
    FiducialFile,
    ModelCheckDecision,
    Plate,
    Reduction,
    RTable,
)
from common.numbers import minus
from equipment.models import Calibrator, CalibratorConfiguration, Equipment, EquipmentCertificate

KEY_FIGURES = ("efl_mm", "cfl_mm", "epsilon_deg", "point_of_symmetry_x_mm", "point_of_symmetry_y_mm")


# What a stored file was read as, kept by its SHA-256 in the shared cache (CACHES["figures"]): a file is
# parsed once, at upload or at its first use, and not again on every page that shows it; a slow workbook
# costs its reader once. ``from_storage()`` reads every file again, checked against its SHA-256 (reverify).
_FROM_STORAGE = contextvars.ContextVar("from_storage", default=False)
PARSED_FILE_TTL_S = None  # for good: the bytes behind a SHA-256 never change


@contextlib.contextmanager
def from_storage():
    """Within it, stored files are read and parsed again, never taken from the cache."""
    token = _FROM_STORAGE.set(True)
    try:
        yield
    finally:
        _FROM_STORAGE.reset(token)


def _parsed(key: str, parse):
    if _FROM_STORAGE.get():
        return parse()
    cache = caches["figures"]
    found = cache.get(key)
    if found is None:
        found = parse()
        cache.set(key, found, timeout=PARSED_FILE_TTL_S)
    return found


def calibrator_digest(calibrator: core.Calibrator) -> str:
    return hashlib.sha256(repr(calibrator).encode()).hexdigest()[:32]


def _named(name: str) -> str:
    """A file's name in a cache key (the messages name the file as it was uploaded), as hex."""
    return hashlib.sha256(name.encode("utf-8", "surrogatepass")).hexdigest()[:16]


def _rtable_key(sha256: str, name: str, calibrator: core.Calibrator) -> str:
    return f"parsed:rtable:{sha256}:{_named(name)}:{calibrator_digest(calibrator)}"


def remember_rtable(rtable: RTable, calibrator: core.Calibrator, table: core.RTable) -> None:
    """Keep what an upload just read (services.rtables_upload), so that no page reads the file again."""
    caches["figures"].set(_rtable_key(rtable.sha256, rtable.file_name, calibrator), table, timeout=PARSED_FILE_TTL_S)


def core_calibrator(configuration: CalibratorConfiguration) -> core.Calibrator:
    """The calibrator of the numerical core, as read from the stored file."""
    return _parsed(f"parsed:calibrator:{configuration.sha256}:{_named(configuration.file_name)}",
                   lambda: core.read_calibrator(bytes(configuration.content), name=configuration.file_name))


def core_rtable(rtable: RTable, calibrator: core.Calibrator) -> core.RTable:
    """The r-table as the core reads it with ``calibrator``, as read from the stored file."""
    return _parsed(_rtable_key(rtable.sha256, rtable.file_name, calibrator),
                   lambda: core.read_rtable(bytes(rtable.content), calibrator, name=rtable.file_name))


def reduction_core_inputs(reduction: Reduction) -> tuple[core.Calibrator, list[core.RTable]]:
    """The core's inputs of a stored reduction, exactly those it was made from: its configuration's
    calibrator and its r-tables, each read again from its stored file as the core reads it."""
    calibrator = core_calibrator(reduction.configuration)
    return calibrator, [core_rtable(rtable, calibrator) for rtable in reduction.rtables.order_by("diameter")]


def core_fiducials(fiducial_file: FiducialFile | None) -> core.FiducialFile | None:
    """The core's fiducial file, read again from the stored file (None for None)."""
    if fiducial_file is None:
        return None
    return _parsed(f"parsed:fiducials:{fiducial_file.sha256}:{_named(fiducial_file.file_name)}",
                   lambda: core.read_fiducials(bytes(fiducial_file.content), name=fiducial_file.file_name))


def active_fiducial_file(plate: Plate) -> FiducialFile | None:
    return plate.fiducial_files.filter(superseded_at__isnull=True).first()


def plate_fiducials(plate: Plate) -> dict | None:
    """The plate's active fiducial file and its frame: FC in comparator coordinates, the angle between
    the lines, and every point (the central image too) in the fiducial frame; None without a file."""
    record = active_fiducial_file(plate)
    if record is None:
        return None
    fiducials = core_fiducials(record)
    frame = core.fiducial_frame(fiducials.coordinates())
    return {"file": record, "centre_mm": [float(v) for v in frame.centre],
            "angle_between_lines_deg": float(frame.angle_between_lines_deg),
            "points": [{"name": name, "line": line, "comparator_mm": (x, y),
                        "frame_mm": tuple(float(v) for v in frame.to_frame((x, y)))}
                       for name, x, y, line in fiducials.points]}


def model_check_decision(calibration: Calibration, inputs_key: str) -> ModelCheckDecision | None:
    """The reviewer's latest decision on the failed model check of the evaluation of these inputs."""
    return calibration.model_check_decisions.filter(inputs_key=inputs_key).select_related("decided_by").first()


def equipment_with_certificates():
    return Equipment.objects.prefetch_related(Prefetch(
        "certificates", queryset=EquipmentCertificate.objects.order_by("-calibrated_on", "-id")))


def certificate_in_force(equipment, day):
    """The calibration certificate of ``equipment`` in force on ``day`` (None when none was: not yet calibrated
    then, or no certificate on file): the newest calibrated on or before it. Without a day, the newest."""
    if equipment is None:
        return None
    certificates = equipment.certificates.all()
    if day is not None:
        certificates = certificates.filter(calibrated_on__lte=day)
    return certificates.order_by("-calibrated_on", "-id").first()


DUE_WARNING_DAYS = 30


def equipment_falling_due(today, within_days: int = DUE_WARNING_DAYS) -> list[dict]:
    """The calibrators, comparators and thermometers whose calibration falls due within ``within_days`` of
    ``today`` or is past due, soonest first, and those with no due date on file:
    {item, what, due, days (to it), overdue_days}."""
    horizon = today + datetime.timedelta(days=within_days)
    found = []
    for calibrator in Calibrator.objects.prefetch_related(newest_configuration_prefetch()):
        configurations = calibrator.configurations_newest_first
        if configurations:
            found.append({"item": calibrator, "what": "calibrator", "due": configurations[0].calibration_due})
    for item in equipment_with_certificates():
        newest = next(iter(item.certificates.all()), None)
        found.append({"item": item, "what": item.get_kind_display().lower(),
                      "due": newest.calibration_due if newest else None})
    due = [{**row, "days": (row["due"] - today).days if row["due"] else None,
            "overdue_days": (today - row["due"]).days if row["due"] and row["due"] < today else 0}
           for row in found if row["due"] is None or row["due"] <= horizon]
    return sorted(due, key=lambda row: (row["due"] is not None, row["due"] or today))


def equipment_used(calibration) -> list[dict]:
    """The comparator and thermometer a calibration records, each with its certificate in force on its date."""
    return [{"role": role, "item": item, "certificate": certificate_in_force(item, calibration.calibrated_on)}
            for role, item in (("Comparator", calibration.comparator), ("Thermometer", calibration.thermometer))
            if item is not None]


def active_rtables(plate: Plate) -> QuerySet[RTable]:
    return plate.rtables.filter(superseded_at__isnull=True).order_by("diameter")


def repeated_files(plate: Plate) -> list[str]:
    """The plate's active files that are, byte for byte (the same SHA-256), another active file of its
    calibration: another plate's, or another diameter's of its own. One exposure would be certified twice."""
    def active(model):
        return model.objects.filter(plate__calibration=plate.calibration_id, superseded_at__isnull=True)

    def what(record) -> str:
        return "fiducial file" if isinstance(record, FiducialFile) else record.diameter

    records = [*active(RTable).select_related("plate"), *active(FiducialFile).select_related("plate")]
    found = []
    for record in (r for r in records if r.plate_id == plate.pk):
        for other in records:
            if other.pk == record.pk and type(other) is type(record):
                continue
            if other.sha256 == record.sha256:
                whose = "this plate's" if other.plate_id == plate.pk else f"plate {other.plate.label}'s"
                found.append(f"{record.file_name} ({what(record)}) is {whose} {what(other)}, "
                             f"{other.file_name} (the same SHA-256 {record.sha256[:12]}…)")
    return found


def latest_reduction(plate: Plate) -> Reduction | None:
    return plate.reductions.order_by("-created_at", "-id").first()


def _search(queryset, search: str, fields: tuple[str, ...]):
    search = search.strip()
    if not search:
        return queryset
    condition = Q()
    for field in fields:
        condition |= Q(**{f"{field}__icontains": search})
    return queryset.filter(condition)


def _sorted(queryset, sort: str, allowed: dict[str, tuple[str, ...]], default: str):
    key = sort.lstrip("-")
    if key not in allowed:  # an unknown column: the default order (which may be descending)
        key, sort = default.lstrip("-"), default
    # The primary key breaks ties in the same direction, so an index serves both.
    order = (*allowed[key], "pk")
    if sort.startswith("-"):
        order = tuple(f"-{field}" for field in order)
    return queryset.order_by(*order)


CUSTOMER_SORTS = {"name": ("name",), "contact": ("contact",), "cameras": ("camera_count",)}
CAMERA_SORTS = {"make": ("make", "model"), "model": ("model",), "serial": ("serial",),
                "customer": ("customer__name",), "focal": ("nominal_focal_length_mm",)}
CALIBRATION_SORTS = {"created": ("created_at",), "camera": ("camera__serial",), "customer": ("camera__customer__name",),
                     "status": ("status",), "calibrated": ("calibrated_on",)}


def customers_list(*, search: str = "", sort: str = "name") -> QuerySet[Customer]:
    queryset = Customer.objects.annotate(camera_count=Count("cameras"))
    return _sorted(_search(queryset, search, ("name", "contact")), sort, CUSTOMER_SORTS, "name")


def cameras_list(*, search: str = "", sort: str = "make", customer: Customer | None = None) -> QuerySet[Camera]:
    queryset = Camera.objects.select_related("customer")
    if customer is not None:
        queryset = queryset.filter(customer=customer)
    queryset = _search(queryset, search, ("make", "model", "serial", "lens_serial", "customer__name"))
    return _sorted(queryset, sort, CAMERA_SORTS, "make")


def calibrators_list() -> QuerySet[Calibrator]:
    return Calibrator.objects.annotate(configuration_count=Count("configurations")).order_by("name", "pk")


def newest_configuration_prefetch() -> Prefetch:
    """Each calibrator's configurations newest first, with their collimators."""
    return Prefetch(
        "configurations",
        queryset=CalibratorConfiguration.objects.order_by("-created_at", "-id").prefetch_related("collimators"),
        to_attr="configurations_newest_first",
    )


def calibrator_configurations(calibrator: Calibrator) -> QuerySet[CalibratorConfiguration]:
    return calibrator.configurations.prefetch_related("collimators").select_related("created_by").order_by(
        "-created_at", "-id"
    )


def calibrations_list(*, search: str = "", status: str = "", sort: str = "-created") -> QuerySet[Calibration]:
    # Plates are prefetched for the page shown, not counted over the whole table.
    queryset = Calibration.objects.select_related("camera__customer", "configuration__calibrator").prefetch_related(
        Prefetch("plates", queryset=Plate.objects.order_by("label")), "certificates")
    if status:
        queryset = queryset.filter(status=status)
    if search.strip():
        # Find the cameras first (thousands of rows), then their calibrations by index; or a certificate's
        # number (CAL-2026-0002), which finds the calibrations it was issued from (every revision's)
        cameras = _search(Camera.objects.all(), search, ("serial", "make", "model", "customer__name"))
        number, revision = _certificate_number(search)
        numbered = Calibration.objects.none()
        if number:  # one filter(): the number and the revision of one certificate
            numbered = Calibration.objects.filter(certificates__number__icontains=number, **(
                {"certificates__revision": revision} if revision is not None else {}))
        numbered = numbered.values("pk")
        queryset = queryset.filter(Q(camera__in=cameras.values("pk")) | Q(pk__in=numbered))
    return _sorted(queryset, sort, CALIBRATION_SORTS, "-created")


def _certificate_number(search: str) -> tuple[str, int | None]:
    """A certificate number as a person may type it: "CAL-2026-0002 rev 1", "CAL-2026-0002, rev. 1",
    "CAL-2026-0002-rev1" (a PDF's name), or a part of it ("2026-0002", "0002"): the number's own part, to be
    found within the numbers, and the revision when one is named."""
    text = re.sub(r"(?i)\.pdf$", "", search.strip())
    found = re.search(r"(?i)[\s,_-]*(rev(ision)?|amendment)\.?[\s_-]*(\d+)$", text)
    if found is None:
        return text.strip(), None
    return text[:found.start()].strip(" ,"), int(found.group(3))


def calibrations_recent(limit: int = 10) -> QuerySet[Calibration]:
    """The newest calibrations that have left the technician's hands (those in progress are in the queues)."""
    return calibrations_list(sort="-created").exclude(status=Calibration.Status.IN_PROGRESS)[:limit]


@dataclass(frozen=True)
class PlateSummary:
    plate: Plate
    reduction: Reduction | None


@dataclass(frozen=True)
class CalibrationSummary:
    calibration: Calibration
    plates: list[PlateSummary]

    @property
    def reduced(self) -> list[Reduction]:
        return [p.reduction for p in self.plates if p.reduction is not None]

    @property
    def superseded_by(self) -> str:
        """For an issued calibration whose every certificate a later revision supersedes: that revision
        ("rev 1"), else "". Its figures are history: the revision's are the camera's."""
        certificates = list(self.calibration.certificates.all())  # prefetched by camera_history
        if not certificates or any(c.superseded_at is None for c in certificates):
            return ""
        latest = max(certificates, key=lambda c: c.revision)
        after = getattr(latest, "amended_by", None)
        return f"rev {after.revision}" if after is not None else "a later revision"

    @property
    def mean(self) -> dict | None:
        """The mean of the plates' key figures, as the paper averages plates 1A and 2B."""
        if len(self.reduced) < 2:
            return None
        return {name: mean(getattr(r, name) for r in self.reduced) for name in KEY_FIGURES}

    @property
    def mixed_parameters(self) -> bool:
        """Plates reduced with different CFL criteria or fit angles (their mean mixes them)."""
        return len({(r.cfl_criterion, r.fit_min_deg) for r in self.reduced}) > 1

    @property
    def figures(self) -> dict | None:
        """The calibration's key figures: the mean of its plates, or its one plate's."""
        if len(self.reduced) == 1:
            return {name: getattr(self.reduced[0], name) for name in KEY_FIGURES}
        return self.mean


def _latest_reductions():
    return Prefetch(
        "reductions",
        queryset=Reduction.objects.defer("result").order_by("-created_at", "-id"),
        to_attr="reductions_newest_first",
    )


def calibration_summary(calibration: Calibration) -> CalibrationSummary:
    plates = calibration.plates.order_by("label").prefetch_related(_latest_reductions())
    return CalibrationSummary(calibration=calibration, plates=_plate_summaries(plates))


def _plate_summaries(plates) -> list[PlateSummary]:
    """Each plate with its newest reduction; the plates come with ``_latest_reductions()`` prefetched."""
    return [PlateSummary(p, p.reductions_newest_first[0] if p.reductions_newest_first else None) for p in plates]


def calibration_detail(pk: int) -> Calibration:
    return Calibration.objects.select_related(
        "camera__customer", "configuration__calibrator", "technician"
    ).get(pk=pk)


@dataclass(frozen=True)
class CflPoint:
    """A calibration's certified CFL for the camera's trend: its date, value and U (k = 2)."""

    date: object
    cfl_mm: float
    expanded_mm: float
    issued: bool


def certified_cfl_points(history: list[CalibrationSummary]) -> list[CflPoint]:
    """The certified CFL of each dated calibration that has a certified evaluation (its latest; an issued
    calibration's is the one its certificate states), oldest first: one point per certificate, so a
    calibration a revision supersedes is left out (the revision's point is the certificate's). Undated
    calibrations are left out too."""
    points = []
    for entry in history:
        calibration = entry.calibration
        evaluations = calibration.certified_evaluations.all()  # prefetched, newest first
        if calibration.calibrated_on is None or not evaluations or entry.superseded_by:
            continue
        cfl = evaluations[0].result["cfl_mm"]
        # its own U (k from its degrees of freedom); evaluations before adjustment 2.0 printed k = 2
        expanded = cfl.get("expanded_uncertainty", 2.0 * cfl["standard_uncertainty"])
        points.append(CflPoint(calibration.calibrated_on, cfl["value"], expanded,
                               calibration.status == Calibration.Status.ISSUED))
    return points


def camera_history(camera: Camera) -> list[CalibrationSummary]:
    """Every calibration of the camera, oldest first, with its plates' latest reductions."""
    calibrations = (
        camera.calibrations.select_related("configuration__calibrator")
        .prefetch_related(Prefetch("plates", queryset=Plate.objects.order_by("label").prefetch_related(
            _latest_reductions())),
            Prefetch("certified_evaluations", queryset=CertifiedEvaluation.objects.order_by("-created_at", "-id")),
            "certificates__amended_by")
        .order_by("calibrated_on", "created_at")
    )
    return [
        CalibrationSummary(calibration=c, plates=_plate_summaries(c.plates.all()))
        for c in calibrations
    ]


def plate_detail(pk: int) -> Plate:
    return Plate.objects.select_related(
        "calibration__camera__customer", "calibration__configuration__calibrator"
    ).get(pk=pk)


def plate_reductions(plate: Plate) -> QuerySet[Reduction]:
    return plate.reductions.defer("result").select_related("created_by").order_by("-created_at", "-id")


def _first_upload(model, plate: Plate) -> dict:
    """For a revision's plate, when and by whom each file copied into it was first received: the row of the
    same bytes (``stored_as``) on the same plate of a calibration it revises, directly or through earlier
    revisions (#31, 12). None for a file received here (and for every file of a calibration that revises
    nothing: the same bytes uploaded twice are two receptions, not a copy)."""
    earlier, calibration = [], plate.calibration
    while calibration.revises_id is not None:
        earlier.append(calibration.revises_id)
        calibration = calibration.revises
    if not earlier:
        return {"received_at": Value(None, output_field=DateTimeField()),
                "received_by": Value(None, output_field=CharField()),
                "received_by_name": Value(None, output_field=CharField())}
    first = model.objects.filter(stored_as=OuterRef("stored_as"), plate__calibration_id__in=earlier,
                                 plate__label=plate.label).order_by("uploaded_at", "id")
    name = Trim(Concat("uploaded_by__first_name", Value(" "), "uploaded_by__last_name", output_field=CharField()))
    return {"received_at": Subquery(first.values("uploaded_at")[:1]),
            "received_by": Subquery(first.values("uploaded_by__username")[:1]),
            "received_by_name": Subquery(first.annotate(name=name).values("name")[:1])}


def plate_rtables_history(plate: Plate) -> QuerySet[RTable]:
    return (plate.rtables.select_related("uploaded_by").annotate(**_first_upload(RTable, plate))
            .order_by("diameter", "-uploaded_at", "-id"))


def active_rtables_received(plate: Plate) -> QuerySet[RTable]:
    """The plate's active r-tables, each with when and by whom it was first received (a revision's copy)."""
    return active_rtables(plate).select_related("uploaded_by").annotate(**_first_upload(RTable, plate))


def plate_fiducials_history(plate: Plate) -> QuerySet[FiducialFile]:
    return (plate.fiducial_files.select_related("uploaded_by").annotate(**_first_upload(FiducialFile, plate))
            .order_by("-uploaded_at", "-id"))





def format_size_mm(text: str) -> tuple[float, float] | None:
    """A format stated as "230 x 230 mm" (width x height), else None."""
    match = CAMERA_FORMAT.match(text or "")
    return None if match is None else (float(match.group(1)), float(match.group(2)))


def square_format_side_mm(camera: Camera) -> float | None:
    """The side of the camera's format when it is a square stated as "230 x 230 mm", else None."""
    size = format_size_mm(camera.format)
    if size is None or size[0] != size[1]:
        return None
    return size[0]


def calibration_conditions(calibration: Calibration, focal_mm: float | None) -> dict:
    """What a certificate states under "Conditions": the fields given, as (label, text) rows (an
    empty one is left out), and the resolving power with its AWAR over the square format at
    ``focal_mm`` (the certified CFL), or why there is no AWAR."""
    given = [
        ("Temperature", f"{calibration.temperature_c:g} °C" if calibration.temperature_c is not None else ""),
        ("Filter", calibration.filter_name + (f", wedge {calibration.filter_wedge_arcsec:g}″"
                                              if calibration.filter_wedge_arcsec is not None else "")),
        ("Magazine", calibration.magazine),
        ("Platen flatness", f"{calibration.platen_flatness_um:g} µm" if calibration.platen_flatness_um is not None
         else ""),
        ("Shutter", calibration.shutter),
        ("Aperture", calibration.aperture),
        ("Light source", calibration.light_source),
    ]
    rows = [(label, text.strip(", ")) for label, text in given if text.strip(", ")]
    readings = calibration.resolving_power_readings()
    side = square_format_side_mm(calibration.camera)
    resolving = None
    if readings:
        resolving = {"readings": readings, "awar_lpmm": None, "awar_note": ""}
        if side is None:
            resolving["awar_note"] = "no AWAR: the camera's format is not stated as a square (e.g. 230 x 230 mm)"
        elif not focal_mm:
            resolving["awar_note"] = "no AWAR: no certified focal length yet"
        else:
            resolving["awar_lpmm"] = core.awar(readings, focal_mm=focal_mm, format_side_mm=side)["awar_lpmm"]
    return {"rows": rows, "resolving_power": resolving, "format_side_mm": side}


# What a result document says, in words: the plate page and the readiness list say it alike.

def swapped(diameter: dict) -> str:
    """A diameter's rows whose banks look swapped, as the readiness list and the plate page say it:
    "banks I and II look swapped in I-II.csv at 30°" ("" when none do)."""
    if not diameter.get("swapped_beta_deg"):
        return ""
    first, second = diameter["banks"]
    angles = ", ".join(f"{b:g}°" for b in diameter["swapped_beta_deg"])
    return f"banks {first} and {second} look swapped in {diameter['source']} at {angles}"


def named_readings(document: dict, plate_label: str | None = None) -> list[str]:
    """Each reading the blunder test names (of the plate labelled ``plate_label``, or of every plate), as a
    person finds it: plate, file, line, bank, angle, how far off."""
    test = document.get("outlier_test") or {}
    labels = [plate.get("label", f"{j + 1}") for j, plate in enumerate(document["plates"])]
    found = []
    for item in document.get("outliers") or []:
        if plate_label is not None and labels[item["plate"]] != plate_label:
            continue
        where = f"{item['file']} line {item['line']}" if item.get("line") else item["file"]
        statistic = test.get("statistic", "w").split(" ")[0]
        found.append(f"plate {labels[item['plate']]}, {where}, bank {item['bank']} at {item['beta_deg']:g}°: "
                     f"{minus(format(item['error_mm'] * 1000, '+.1f'))} µm from what the other readings say "
                     f"({statistic} = {minus(format(item['w'], '.1f'))}, critical {item['critical_value']:.2f})")
    return found
