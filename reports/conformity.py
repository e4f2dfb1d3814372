"""Statements of conformity (ISO/IEC 17025 7.8.6) by the decision rule agreed with the customer.

ILAC-G8:09/2019: with simple acceptance (w = 0, 4.2.1) a value inside the limits conforms and one outside
does not; with guarded acceptance at w = U (4.2.2) a value inside the limits by more than its expanded
uncertainty conforms, one beyond them by more than U does not, and one in between cannot be decided at this
uncertainty. Each statement names its figure, its value and U, the limit and the rule; no specification, no
statement.
"""

import math
from dataclasses import asdict, dataclass

from common.numbers import expanded

CONFORMS = "conforms"
DOES_NOT_CONFORM = "does not conform"
UNDECIDED = "cannot be decided at this uncertainty"

RISK_BASIS = {
    "simple": ("Simple acceptance, w = 0 (ILAC-G8:09/2019, 4.2.1): a value inside the limit conforms, one outside "
               "does not. The risk is shared: for a value at the limit the probability that the true value lies "
               "beyond it is up to 50 %."),
    "guarded": ("Guarded acceptance, w = U (ILAC-G8:09/2019, 4.2.2): a value inside the limit by more than its "
                "expanded uncertainty U conforms, one beyond it by more than U does not conform, one in between "
                "cannot be decided at this uncertainty. The probability of a false statement is at most 2.5 % "
                "(one-sided, for a coverage probability of 95 %; reached for a true value at the limit)."),
}


@dataclass(frozen=True)
class Statement:
    figure: str
    value: float | None
    expanded_uncertainty: float | None
    unit: str
    limit: str
    verdict: str
    note: str = ""

    def to_dict(self) -> dict:
        return asdict(self)


def decide(value: float, u_expanded: float, *, lower: float | None = None, upper: float | None = None,
           rule: str = "simple") -> str:
    """The verdict of one value against its limits by the rule (``simple`` or ``guarded``)."""
    w = u_expanded if rule == "guarded" else 0.0
    if (lower is None or value >= lower + w) and (upper is None or value <= upper - w):
        return CONFORMS
    if rule == "simple" or (lower is not None and value < lower - w) or (upper is not None and value > upper + w):
        return DOES_NOT_CONFORM
    return UNDECIDED


def _worst(verdicts: list[str]) -> str:
    if DOES_NOT_CONFORM in verdicts:
        return DOES_NOT_CONFORM
    return UNDECIDED if UNDECIDED in verdicts else CONFORMS


def statements(specification, document: dict | None, awar_lpmm: float | None = None) -> list[Statement]:
    """The statements of conformity of a certified document against ``specification`` (None: none)."""
    if specification is None:
        return []
    rule, found = specification.rule, []
    if document is None:
        return [Statement("the certified figures", None, None, "", "the specification", UNDECIDED,
                          "no certified figures")]
    low, high = specification.cfl_min_mm, specification.cfl_max_mm
    if low is not None or high is not None:
        q = document["cfl_mm"]
        limit = " and ".join(part for part in (f"≥ {low:.4f} mm" if low is not None else "",
                                               f"≤ {high:.4f} mm" if high is not None else "") if part)
        found.append(Statement("CFL", q["value"], expanded(q), "mm", limit,
                               decide(q["value"], expanded(q), lower=low, upper=high, rule=rule)))
    if specification.distortion_max_um is not None:
        found.append(_distortion(document, specification.distortion_max_um / 1000.0, rule))
    if specification.ppa_offset_max_mm is not None:
        found.append(_ppa(document, specification.ppa_offset_max_mm, rule))
    if specification.resolving_power_min_lpmm is not None:
        limit = f"≥ {specification.resolving_power_min_lpmm:g} lines/mm"
        if awar_lpmm is None:
            found.append(Statement("AWAR", None, None, "lines/mm", limit, UNDECIDED, "no AWAR was determined"))
        else:
            found.append(Statement("AWAR", awar_lpmm, 0.0, "lines/mm", limit,
                                   decide(awar_lpmm, 0.0, lower=specification.resolving_power_min_lpmm, rule=rule),
                                   "read visually; no uncertainty is stated for it, so its guard band is zero"))
    return found


def _distortion(document: dict, limit_mm: float, rule: str) -> Statement:
    """The largest |distortion|: every certified semi-diagonal when the 2θ term is certified, else the
    certified curve at the field angles (or at the calibrated angles)."""
    certified = [entry for entry in document.get("distortion_semi_diagonals") or () if entry.get("certified")]
    rows = ([row for entry in certified for row in entry["distortion"]] if certified
            else document.get("distortion_at_angles") or document["distortion"])
    verdicts = [decide(abs(row["mm"]["value"]), expanded(row["mm"]), upper=limit_mm, rule=rule) for row in rows]
    largest = max(rows, key=lambda row: abs(row["mm"]["value"]))
    where = "per semi-diagonal" if certified else "the curve"
    return Statement("Largest |distortion|", abs(largest["mm"]["value"]) * 1000.0,
                     expanded(largest["mm"]) * 1000.0, "µm", f"≤ {limit_mm * 1000.0:g} µm", _worst(verdicts),
                     f"{where}, at {largest['beta_deg']:g}°; every angle judged")


def _ppa(document: dict, limit_mm: float, rule: str) -> Statement:
    """The PPA's distance from the fiducial centre, with U from its x and y (their correlation neglected)."""
    fiducials = document.get("fiducials") or {}
    ppa = fiducials.get("ppa_mm")
    limit = f"≤ {limit_mm:g} mm"
    if not ppa or not fiducials.get("ppa_determined", fiducials.get("ppa_separate_from_symmetry", True)):
        return Statement("PPA from the fiducial centre", None, None, "mm", limit, UNDECIDED,
                         "the PPA is not determined (no fiducial file, or one orientation)")
    x, y = ppa["x"]["value"], ppa["y"]["value"]
    ux, uy = expanded(ppa["x"]), expanded(ppa["y"])
    r = math.hypot(x, y)
    u_r = math.hypot(x * ux, y * uy) / r if r > 0 else max(ux, uy)
    return Statement("PPA from the fiducial centre", r, u_r, "mm", limit, decide(r, u_r, upper=limit_mm, rule=rule),
                     "U of the distance from those of x and y")


def calibration_conformity(calibration, document: dict | None, conditions: dict) -> dict | None:
    """The calibration's specification, its statements and the rule's risk basis (None: no specification)."""
    from calibration.models import Specification

    specification = Specification.objects.filter(calibration=calibration).first()
    if specification is None:
        return None
    resolving = conditions.get("resolving_power") or {}
    return {"specification": specification, "rule": specification.get_rule_display(),
            "risk_basis": RISK_BASIS[specification.rule],
            "statements": statements(specification, document, resolving.get("awar_lpmm"))}
