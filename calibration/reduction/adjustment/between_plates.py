"""Each plate adjusted alone: Cochran's Q and the spread between plates (DerSimonian-Laird)."""

import math

import numpy as np
from scipy import stats

from .propagation import Propagation
from .solve import fit_statistics, linearised

# Cochran's Q on the plates' CFLs: the plates disagree beyond their own uncertainties.
BETWEEN_PLATES_LEVEL = 0.01


# The certified figures that do not depend on a plate's orientation: what plates adjusted alone can be compared on.
_PLATE_INVARIANT = ("cfl", "f", "distortion", "field", "coefficients")


def _plate_invariant_rows(columns) -> list[int]:
    rows = []
    for name in _PLATE_INVARIANT:
        column = columns[name]
        rows += list(range(column.start, column.stop)) if isinstance(column, slice) else [column]
    return rows


def compare_plates(model, alone, values, sensitivity, propagation, uncertainties, criterion):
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
    failed = [(j, item) for j, (_, item) in enumerate(alone) if isinstance(item, str)]
    if failed:
        note = "; ".join(f"plate {j + 1} alone: {message}" for j, message in failed)
        return {"note": f"not compared: {note}"}, [None] * n, None
    per_plate = []
    for single, solution in alone:
        try:
            _, _, own_values, own_sensitivity = linearised(single, solution, criterion)
        except ValueError as error:
            return {"note": f"not compared: {error}"}, [None] * n, None
        if own_values.shape != values.shape:
            return {"note": "not compared: the plates do not measure the same collimators"}, [None] * n, None
        dof, chi2, sigma0, p_value, scale = fit_statistics(single, solution[1])
        own = Propagation(single, uncertainties, scale, dof)
        figures = own.quantities(own_values, own_sensitivity)[0]
        per_plate.append({"values": own_values, "independent": own.own_variance(own_sensitivity), "chi2": chi2,
                          "dof": dof,
                          "sigma0": sigma0, "p_value": p_value, "figures": figures})
    pooled_chi2, pooled_dof = sum(p["chi2"] for p in per_plate), sum(p["dof"] for p in per_plate)
    within_sigma0 = math.sqrt(pooled_chi2 / pooled_dof) if pooled_dof > 0 else float("nan")
    within_p = float(stats.chi2.sf(pooled_chi2, pooled_dof)) if pooled_dof > 0 else float("nan")
    within_scale = within_sigma0 if pooled_dof > 0 and within_p < 0.01 and within_sigma0 > 1.0 else 1.0

    columns = model.columns
    invariant = _plate_invariant_rows(columns)
    level = BETWEEN_PLATES_LEVEL
    own_variance = within_scale**2 * propagation.own_variance(sensitivity)  # the joint figure's own
    statistics = {}
    for i in invariant:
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
    flagged = columns["cfl"] in statistics and statistics[columns["cfl"]]["p_value"] < level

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

    i_cfl, distortion = columns["cfl"], range(columns["distortion"].start, columns["distortion"].stop)
    plates_alone = []
    for j, p in enumerate(per_plate):
        figures = p["figures"]
        plates_alone.append({
            "cfl_mm": figures[i_cfl].to_dict(),
            "epsilon_deg": figures[columns["epsilon"]].scaled(180.0 / math.pi).to_dict(),
            "distortion": [{"beta_deg": float(beta), "mm": figures[i].to_dict(), "en": en(i, j)}
                           for beta, i in zip(model.nominal_deg, distortion)],
            "sigma0": p["sigma0"], "dof": p["dof"], "p_value": p["p_value"],
            "en": {"cfl": en(i_cfl, j)},
        })
    document = {
        "test": "Cochran's Q of the plates adjusted alone, on the CFL",
        "level": level, "plates": n,
        "estimator": "DerSimonian-Laird", "dof": n - 1,
        "within_plates": {"sigma0": within_sigma0, "dof": pooled_dof, "p_value": within_p,
                          "uncertainty_scale": within_scale},
        "disagree": flagged, "budgeted": flagged,
        "cfl": _q_entry(statistics.get(i_cfl)),
        "distortion": [{"beta_deg": float(beta), **(_q_entry(statistics.get(i)) or {})}
                       for beta, i in zip(model.nominal_deg, distortion)],
        "note": None,
    }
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


def _q_entry(item):
    if item is None:
        return None
    return {"q": item["q"], "p_value": item["p_value"], "tau_mm": math.sqrt(item["tau2"]),
            "u_between_mm": math.sqrt(item["between"])}
