"""The uncertainty budget: one line per source and what it adds to the certified figures."""

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class BudgetLine:
    """One source of uncertainty: its own standard uncertainty, how it acts (its correlation
    structure), its degrees of freedom (None: infinite), and what it adds (k = 1, mm) to the CFL,
    to the distortion at the largest angle and to the point of symmetry (root sum of squares of x and y)."""

    source: str
    standard_uncertainty: float
    unit: str
    cfl_mm: float
    distortion_max_angle_mm: float
    point_of_symmetry_mm: float | None
    structure: str = ""
    dof: float | None = None

    def to_dict(self) -> dict:
        return {"source": self.source, "standard_uncertainty": self.standard_uncertainty, "unit": self.unit,
                "structure": self.structure, "dof": self.dof,
                "cfl_mm": self.cfl_mm, "distortion_max_angle_mm": self.distortion_max_angle_mm,
                "point_of_symmetry_mm": self.point_of_symmetry_mm}


# The stated sources: their name, the input that states their size, its unit, how they act, and their share's
# name in the propagation. "{expansion}" is the stated expansion (ppm/K).
SOURCES = (
    ("comparator r (random)", "u_r_mm", "mm", "independent for every r", "r"),
    ("calibrated collimator angles (common to every plate)", "u_beta_deg", "deg",
     "one error per collimator, the same on every plate", "angles"),
    ("pointing of the central image", "u_center_mm", "mm", "per plate and coordinate", "pointing"),
    ("set-up tip repeatability (each plate's tip about the common one)", "u_tip_repeat_deg",
     "deg", "per plate and component (parameters with pseudo-observations)", "repeat"),
    ("comparator scale", "scale_ppm", "ppm", "one s for every r of every plate (and the marks)", "scale"),
    ("temperature (plate glass against the comparator's scale)", "u_temperature_c", "degC",
     "a scale common to every plate: {expansion:g} ppm/K x u(t)", "temperature"),
    ("plate flatness (emulsion dome h (rho/f)^2)", "flatness_mm", "mm",
     "one dome per plate, common to its images (parameters with pseudo-observations)", "flatness"),
    ("platen flatness (one dome h (rho/f)^2 common to every plate)", "platen_flatness_mm", "mm",
     "one dome for every plate of the calibration (a parameter with its pseudo-observation)", "platen"),
    ("lens decentring (not determined; stated bound on its profile)", "decentring_mm", "mm",
     "rectangular on a disc; the point of symmetry only", "decentring"),
)


def budget(model, options, parts, fit, between_plates) -> tuple[BudgetLine, ...]:
    """One line per source: the stated ones, then where the residuals scatter beyond the stated u the model
    discrepancy, and where the spread between plates is budgeted (``between_plates``, else None) that spread;
    each with what it adds to the CFL, to the distortion at the largest angle and to the point of symmetry."""
    sources = [source for source in SOURCES if options.method != "2.0" or source[-1] != "platen"]  # 2.0: no common dome
    lines = [(name, getattr(options, size), unit, structure.format(expansion=options.expansion_ppm_per_k), None,
              parts[key]) for name, size, unit, structure, key in sources]
    discrepancy = _discrepancy(options, fit, between_plates)
    if discrepancy is not None:
        lines.append((*discrepancy, parts["discrepancy"]))
    if between_plates is not None:
        lines.append(("reproducibility between plates (their spread beyond their own uncertainties, "
                      "DerSimonian-Laird)", (between_plates["cfl"] or {}).get("tau_mm", 0.0), "mm",
                      "one departure per plate, the same on all its images; estimated from the plates adjusted "
                      "alone", model.n_plates - 1, parts["between"]))
    i_last, i_pos = 1 + len(model.nominal_deg), model.columns["symmetry"].start
    return tuple(
        BudgetLine(source=name, standard_uncertainty=value, unit=unit, structure=structure, dof=line_dof,
                   cfl_mm=float(math.sqrt(part[0])), distortion_max_angle_mm=float(math.sqrt(part[i_last])),
                   point_of_symmetry_mm=float(math.sqrt(part[i_pos] + part[i_pos + 1])) if model.separable else None)
        for name, value, unit, structure, line_dof, part in lines
    )


def _discrepancy(options, fit, between_plates):
    """The model discrepancy's line (name, size, unit, structure, dof), None where the residuals do not scatter
    more than the stated u allow. Where they do, the adjustment's own share (r, pointing, tip repeatability,
    each plate's dome; never the stated external inputs) grows by sigma0^2 (the Birge ratio), stated as the r
    scatter that it amounts to; estimated with the fit's dof (the plates' pooled where their spread is budgeted)."""
    sigma0, scale, dof = fit
    within = None if between_plates is None else between_plates["within_plates"]
    if not (scale > 1.0 or (within is not None and within["uncertainty_scale"] > 1.0)):
        return None
    if within is None:
        name, structure, line_scale, line_dof = (
            f"model discrepancy (residuals beyond the stated u, sigma0 = {sigma0:.2f})",
            "the adjustment's own share grown by sigma0^2 (Birge ratio)", scale, dof)
    else:
        name = (f"model discrepancy (residuals beyond the stated u within the plates, sigma0 = "
                f"{within['sigma0']:.2f}; {sigma0:.2f} over the plates for the point of symmetry and tip)")
        structure = ("the adjustment's own share grown by sigma0^2 (Birge ratio): the plates' pooled for the "
                     "CFL and distortion, the adjustment's for the rest")
        line_scale, line_dof = within["uncertainty_scale"], within["dof"]
    return name, options.u_r_mm * math.sqrt(max(line_scale**2 - 1.0, 0.0)), "mm", structure, line_dof
