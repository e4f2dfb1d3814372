"""Re-verification: reduce issued calibrations again from what was stored, and compare.

Every number of each plate's reduction and of the certified figures (the
calibration adjustment the certificate states) is compared with a fresh
computation from the same r-tables, calibrator configuration, parameters and
uncertainties: lengths to 0.0005 mm, angles to 0.0001 degree.
"""

from dataclasses import dataclass

from calibration import reduction as core
from calibration.selectors import from_storage, reduction_core_inputs
from reports.certification import adjust, stated_fiducial_file

TOLERANCE_MM = 0.0005
TOLERANCE_DEG = 0.0001


@dataclass(frozen=True)
class Difference:
    certificate: str
    plate: str
    path: str
    certified: float
    recomputed: float

    def __str__(self):
        return (f"{self.certificate} plate {self.plate}: {self.path} certified {self.certified:.6f}, "
                f"recomputed {self.recomputed:.6f}")


def reverify_certificate(certificate) -> list[Difference]:
    """Every figure of the certificate, recomputed from its stored files read again (never from the cache of
    parsed files), each checked against its SHA-256."""
    with from_storage():
        return _reverify(certificate)


def _reverify(certificate) -> list[Difference]:
    differences = []
    for reduction in certificate.reductions.select_related("plate", "configuration"):
        calibrator, tables = reduction_core_inputs(reduction)
        fresh = core.reduce_plate(calibrator, tables, orientation_deg=reduction.orientation_deg,
                                  fit_min_deg=reduction.fit_min_deg, cfl_criterion=reduction.cfl_criterion).to_dict()
        for path, certified, recomputed in _compare(reduction.result, fresh):
            differences.append(Difference(str(certificate), reduction.plate.label, path, certified, recomputed))
    differences += _stated_configuration(certificate)
    if certificate.certified is not None:
        differences += _reverify_certified(certificate)
    return differences


def _stated_configuration(certificate) -> list[Difference]:
    """The calibrator configuration the certificate names is the one its figures were computed with."""
    stated = certificate.snapshot.get("configuration", {}).get("id")
    if stated is None:
        return []
    used = {r.configuration_id for r in certificate.reductions.all()}
    if certificate.certified is not None:
        used.add(certificate.certified.inputs["configuration"][0])
    return [Difference(str(certificate), "all", "stated calibrator configuration", float(stated), float(other))
            for other in sorted(used) if other != stated]


def _reverify_certified(certificate) -> list[Difference]:
    """The certified figures, adjusted again from the reductions and inputs the evaluation names."""
    evaluation = certificate.certified
    inputs = evaluation.inputs
    reductions = {r.pk: r for r in certificate.reductions.select_related("plate", "configuration")}
    plates = []
    for entry in inputs["plates"]:
        label, reduction_id = entry[:2]
        reduction = reductions.get(reduction_id)
        if reduction is None:
            return [Difference(str(certificate), label, "certified: the plate's reduction", float(reduction_id),
                               float("nan"))]
        plates.append((label, reduction, list(reduction.rtables.order_by("diameter")), stated_fiducial_file(entry)))
    fresh = adjust(plates[0][1].configuration, plates, inputs)
    return [Difference(str(certificate), "all", f"certified.{path}", certified, recomputed)
            for path, certified, recomputed in _compare(evaluation.result, fresh)]


def _compare(certified, fresh, path=""):
    """(path, certified, recomputed) for every number beyond its tolerance, or missing."""
    if isinstance(certified, dict):
        for key, value in certified.items():
            yield from _compare(value, fresh.get(key) if isinstance(fresh, dict) else None,
                                f"{path}.{key}" if path else key)
    elif isinstance(certified, list):
        for i, value in enumerate(certified):
            other = fresh[i] if isinstance(fresh, list) and i < len(fresh) else None
            yield from _compare(value, other, f"{path}[{i}]")
    elif isinstance(certified, (int, float)) and not isinstance(certified, bool):
        if not isinstance(fresh, (int, float)):
            yield path, float(certified), float("nan")
            return
        tolerance = TOLERANCE_DEG if path.endswith("_deg") else TOLERANCE_MM
        if path.rsplit(".", 1)[-1] in ("beta_deg", "fit_min_deg", "orientation_deg", "t"):
            tolerance = 1e-9  # inputs and geometry: they must come back exactly
        if abs(certified - fresh) > tolerance:
            yield path, float(certified), float(fresh)
