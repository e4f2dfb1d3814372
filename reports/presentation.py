"""One presentation of the certified figures (issue #22, 2): the names, frames, units and digits with which the
calibration page, the camera's history, the customers' portal and the certificate state them.

Names: CFL; principal distance; PPA (principal point of autocollimation) and PoS (point of symmetry), each with
the frame it is measured in, "from FC" (the fiducial centre) or "from the PPA". Units: mm for focal lengths and
positions (to 0.001 mm), µm for distortion (to 0.1 µm), ′ for the tip of the set-up (to 0.1′); each stated once,
in the figure's name. Every value is printed with its expanded uncertainty U and the basis of U.
"""

from dataclasses import dataclass

from common.numbers import basis, expanded, minutes, mm


@dataclass(frozen=True)
class Figure:
    key: str
    name: str  # with its frame
    unit: str
    value: str
    expanded: str  # U, in the same unit
    basis: str  # k and the degrees of freedom
    interval: str  # the 95 % coverage interval
    certified: bool = True  # False: a diagnostic (the tip of the set-up)


def _figure(key, name, unit, q, show=mm, certified=True) -> Figure:
    low, high = q.get("interval_95") or (None, None)
    return Figure(key, name, unit, show(q["value"]), show(expanded(q)), basis(q),
                  f"{show(low)} … {show(high)}" if low is not None else "", certified)


def headline(certified: dict | None) -> list[Figure]:
    """The figures a certificate states first, in the order it states them: CFL, principal distance, the PPA
    and the PoS from FC (with fiducial files), the PoS from the PPA (with plates at two orientations), the tip."""
    if not certified:
        return []
    selection = (certified.get("distortion_model") or {}).get("selection") or {}
    mean_curve = ", of the mean curve" if selection.get("asymmetry_used") else ""
    figures = [_figure("cfl", f"Calibrated focal length (CFL){mean_curve}", "mm", certified["cfl_mm"]),
               _figure("principal_distance", "Principal distance", "mm", certified["principal_distance_mm"])]
    fiducials = certified.get("fiducials") or {}
    for key, label in (("ppa_mm", "PPA"), ("point_of_symmetry_mm", "PoS")):
        point = fiducials.get(key)
        if point:
            figures += [_figure(f"{key}_fc_{axis}", f"{label} {axis}, from FC", "mm", point[axis]) for axis in "xy"]
    symmetry = certified.get("point_of_symmetry_mm")
    if symmetry:
        figures += [_figure(f"pos_ppa_{axis}", f"PoS {axis}, from the PPA", "mm", symmetry[axis]) for axis in "xy"]
    figures.append(_figure("tip", "Tip of the set-up ε (diagnostic)", "′",
                           certified["tipping"]["epsilon_deg"], show=minutes, certified=False))
    return figures
