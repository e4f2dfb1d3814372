"""Reads: the queries of the pages and the core objects made from stored files."""

from django.db.models import Prefetch

from calibration import reduction as core
from calibration.models import Calibration, CalibratorConfiguration, Plate, Reduction, RTable


def core_calibrator(configuration: CalibratorConfiguration) -> core.Calibrator:
    """The calibrator of the numerical core, read again from the stored file."""
    return core.read_calibrator(bytes(configuration.content), name=configuration.file_name)


def core_rtable(rtable: RTable, calibrator: core.Calibrator) -> core.RTable:
    return core.read_rtable(bytes(rtable.content), calibrator, name=rtable.file_name)


def active_rtables(plate: Plate):
    return plate.rtables.filter(superseded_at__isnull=True).order_by("diameter")


def latest_reduction(plate: Plate) -> Reduction | None:
    return plate.reductions.order_by("-created_at", "-id").first()


def calibrations_recent(limit: int = 20):
    latest = Reduction.objects.order_by("plate", "-created_at", "-id")
    return (
        Calibration.objects.select_related("camera__customer", "configuration__calibrator")
        .prefetch_related(Prefetch("plates", queryset=Plate.objects.order_by("label")))
        .prefetch_related(Prefetch("plates__reductions", queryset=latest))
        .order_by("-created_at")[:limit]
    )


def plate_detail(pk: int) -> Plate:
    return Plate.objects.select_related(
        "calibration__camera__customer", "calibration__configuration__calibrator"
    ).get(pk=pk)
