"""Each plate adjusted alone: Cochran's Q and the spread between plates (DerSimonian-Laird)."""

import math

import numpy as np
from scipy import stats

from .model import Model
from .propagation import Propagation
from .solve import fit_statistics, linearised, model_check, solve

# Cochran's Q on the plates' CFLs: the plates disagree beyond their own uncertainties.
BETWEEN_PLATES_LEVEL = 0.01
# The certified figures that do not depend on a plate's orientation: what plates adjusted alone can be compared on.
_PLATE_INVARIANT = ("cfl", "f", "distortion", "field", "coefficients")


def adjust_alone(calibrator, plates, starts, options, asymmetry: bool) -> list:
    """Each plate adjusted alone, with the model the calibration chose: (its model, its solution or why it
    has none)."""
    alone = []
    for plate, start in zip(plates, starts):
        single = Model(calibrator, [plate], options, asymmetry=asymmetry)
        try:
            alone.append((single, solve(single, single.start([start]))))
        except ValueError as error:
            alone.append((single, str(error)))
    return alone


def compare_plates(model, alone, values, sensitivity, propagation, options):
    """Each plate adjusted alone, compared with the others on the plate-invariant figures (CFL, distortion,
    coefficients): Cochran's Q on each, with each plate's own uncertainty less what every plate shares (the
    calibrated angles, the common dome, the scale), grown by the plates' pooled Birge ratio. Where Q on the
    CFL, the certificate's headline, rejects agreement at BETWEEN_PLATES_LEVEL, the spread between plates
    is estimated for every plate-invariant figure (DerSimonian-Laird tau^2, zero where Q <= plates - 1) and
    budgeted as its own line with the plates' degrees of freedom less one; those figures then take the
    plates' pooled Birge ratio (their scatter within the plates) in place of the adjustment's, which holds
    the spread too. Returns (the document's "between_plates", each plate's "alone", per-figure scales, dofs
    and between-plate variances, or None where nothing is budgeted)."""
    n = len(alone)
    per_plate = _plates_alone(alone, values, options)
    if isinstance(per_plate, str):
        return {"note": f"not compared: {per_plate}"}, [None] * n, None
    pooled_chi2, pooled_dof = sum(p["chi2"] for p in per_plate), sum(p["dof"] for p in per_plate)
    within_sigma0, within_p, within_scale = model_check(pooled_chi2, pooled_dof)
    invariant = [i for name in _PLATE_INVARIANT for i in model.rows_of(name)]
    own_variance = within_scale**2 * propagation.own_variance(sensitivity)  # the joint figure's own
    statistics = _cochran(per_plate, invariant, within_scale)
    i_cfl, distortion = model.columns["cfl"], model.rows_of("distortion")
    flagged = i_cfl in statistics and statistics[i_cfl]["p_value"] < BETWEEN_PLATES_LEVEL
    document = {
        "test": "Cochran's Q of the plates adjusted alone, on the CFL",
        "level": BETWEEN_PLATES_LEVEL, "plates": n,
        "estimator": "DerSimonian-Laird", "dof": n - 1,
        "within_plates": {"sigma0": within_sigma0, "dof": pooled_dof, "p_value": within_p,
                          "uncertainty_scale": within_scale},
        "disagree": flagged, "budgeted": flagged,
        "cfl": _q_entry(statistics.get(i_cfl)),
        "distortion": [{"beta_deg": float(beta), **(_q_entry(statistics.get(i)) or {})}
                       for beta, i in zip(model.nominal_deg, distortion)],
        "note": None,
    }
    plates_alone = _alone_documents(model, per_plate, statistics, values, own_variance)
    if not flagged:
        return document, plates_alone, None
    scales = np.full(len(values), propagation.scale)
    dofs = np.full(len(values), float(propagation.dof))
    between = np.zeros(len(values))
    for i in invariant:
        scales[i], dofs[i] = within_scale, pooled_dof
        if i in statistics:
            between[i] = statistics[i]["between"]
    return document, plates_alone, (scales, dofs, between)


def _plates_alone(alone, values, options) -> list[dict] | str:
    """Each plate's own figures and fit (its model check, its figures' variance from its own sources), or why
    the plates cannot be compared: one not adjusted, not determined, or not measuring the same collimators."""
    failed = [(j, item) for j, (_, item) in enumerate(alone) if isinstance(item, str)]
    if failed:
        return "; ".join(f"plate {j + 1} alone: {message}" for j, message in failed)
    per_plate = []
    for single, solution in alone:
        try:
            _, own_values, own_sensitivity = linearised(single, solution, options.cfl_criterion)
        except ValueError as error:
            return str(error)
        if own_values.shape != values.shape:
            return "the plates do not measure the same collimators"
        dof, chi2, sigma0, p_value, scale = fit_statistics(single, solution[1])
        own = Propagation(single, options, scale, dof)
        figures = own.quantities(own_values, own_sensitivity)[0]
        per_plate.append({"values": own_values, "independent": own.own_variance(own_sensitivity), "chi2": chi2,
                          "dof": dof, "sigma0": sigma0, "p_value": p_value, "figures": figures})
    return per_plate


def _cochran(per_plate, rows, within_scale) -> dict:
    """Cochran's Q of the plates on each figure of ``rows``, the spread tau^2 between them (DerSimonian-Laird)
    and what it adds to the variance of their weighted mean; a figure that some plate has no variance of its
    own for is left out."""
    n = len(per_plate)
    statistics = {}
    for i in rows:
        g = np.array([p["values"][i] for p in per_plate])
        v = within_scale**2 * np.array([p["independent"][i] for p in per_plate])
        if np.any(v <= 0):
            continue
        w = 1.0 / v
        s1, s2 = w.sum(), (w * w).sum()
        mean = float(w @ g / s1)
        q = float(w @ (g - mean) ** 2)
        tau2 = max(0.0, (q - (n - 1)) / (s1 - s2 / s1))
        statistics[i] = {"q": q, "p_value": float(stats.chi2.sf(q, n - 1)), "tau2": tau2,
                         "between": tau2 * float(((w / s1) ** 2).sum()), "g": g, "v": v}
    return statistics


def _alone_documents(model, per_plate, statistics, values, own_variance) -> list[dict]:
    """Each plate's "alone": its CFL, tip and distortion, its model check, and E_n against the certified
    figures."""
    i_cfl, i_epsilon, distortion = model.columns["cfl"], model.columns["epsilon"], model.rows_of("distortion")

    def en(i, j):
        """E_n of plate j against the certified figure: (g_j - g) / (2 sqrt(u_j^2 - u_g^2)), both with only
        what is the plates' own (the certified figure is their weighted mean, so its u is part of u_j)."""
        item = statistics.get(i)
        if item is None:
            return None
        difference = item["g"][j] - values[i]
        variance = item["v"][j] - own_variance[i]
        variance = variance if variance > 0 else item["v"][j]
        return float(difference / (2.0 * math.sqrt(variance)))

    return [{
        "cfl_mm": p["figures"][i_cfl].to_dict(),
        "epsilon_deg": p["figures"][i_epsilon].scaled(180.0 / math.pi).to_dict(),
        "distortion": [{"beta_deg": float(beta), "mm": p["figures"][i].to_dict(), "en": en(i, j)}
                       for beta, i in zip(model.nominal_deg, distortion)],
        "sigma0": p["sigma0"], "dof": p["dof"], "p_value": p["p_value"],
        "en": {"cfl": en(i_cfl, j)},
    } for j, p in enumerate(per_plate)]


def _q_entry(item):
    if item is None:
        return None
    return {"q": item["q"], "p_value": item["p_value"], "tau_mm": math.sqrt(item["tau2"]),
            "u_between_mm": math.sqrt(item["between"])}
