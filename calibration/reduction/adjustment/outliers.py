"""Data snooping: every measured r tested for a blunder by its normalised residual."""

import math

import numpy as np
from scipy import stats

from .solve import MODEL_CHECK_LEVEL, fit_statistics

# Data snooping: the probability that a calibration with no blunder names one (Sidak over its readings).
OUTLIER_FAMILY_LEVEL = 0.01
OUTLIER_MAX_NAMED = 5


def snoop(model, residuals, jacobian) -> tuple[dict, tuple, tuple]:
    """Data snooping (Baarda): the normalised residual of every measured r, w_i = e_i / sqrt(q_ii), e the
    weighted residuals and q_ii the diagonal of their cofactor matrix I - J (J'J)^-1 J'. With the stated
    variance (the model check passes) w is normal; where the check fails, the variance is the data's and
    the test is Pope's tau = w / sigma0, against the tau distribution of the fit's degrees of freedom.
    The largest is named when it passes the critical value of the per-reading level that makes the
    family-wise level OUTLIER_FAMILY_LEVEL (Sidak), then set aside and the rest tested again (linearised at
    the solution), up to OUTLIER_MAX_NAMED. A named reading stays in the adjustment: a person decides.
    Returns the test, the readings named and their rows."""
    dof, _, sigma0, p_value, _ = fit_statistics(model, residuals)
    pope = dof > 0 and p_value < MODEL_CHECK_LEVEL and dof > 1
    per_reading = 1.0 - (1.0 - OUTLIER_FAMILY_LEVEL) ** (1.0 / model.n_r)
    active = np.ones(len(residuals), dtype=bool)
    e = residuals.copy()
    named, rows_named, largest = [], [], None
    for _ in range(OUTLIER_MAX_NAMED + 1):
        u = np.linalg.qr(jacobian[active])[0]  # J has full column rank (checked by the propagation)
        q = np.zeros(len(residuals))
        q[active] = 1.0 - (u * u).sum(axis=1)
        test_dof = int(active.sum()) - model.size
        rows = np.flatnonzero(active[:model.n_r] & (q[:model.n_r] > 1e-9))
        if not len(rows) or test_dof <= 1:
            break
        sigma, critical = _sigma_and_critical_value(pope, e[active], test_dof, per_reading)
        statistic = e[rows] / np.sqrt(q[rows]) / sigma
        k = int(np.argmax(np.abs(statistic)))
        i = int(rows[k])
        entry = _reading(model, i, float(statistic[k]), float(e[i]) * model.u_r_mm, float(q[i]))
        if largest is None:
            largest = entry | {"critical_value": critical}
        if abs(statistic[k]) <= critical or len(named) >= OUTLIER_MAX_NAMED:
            break
        named.append(entry | {"critical_value": critical})
        rows_named.append(i)
        # set it aside; the others' residuals as the linearised adjustment without it gives them
        active[i] = False
        step = np.linalg.lstsq(jacobian[active], -e[active], rcond=None)[0]
        e = e + jacobian @ step
    return _test_document(model.n_r, per_reading, pope, sigma0, dof, largest, named), tuple(named), tuple(rows_named)


def _sigma_and_critical_value(pope, active_residuals, test_dof, per_reading) -> tuple[float, float]:
    """The scale of the normalised residuals and the critical value at the per-reading level: Pope's tau (the
    data's sigma, the tau distribution of ``test_dof``) or Baarda's w (the stated sigma, the normal)."""
    if not pope:
        return 1.0, float(stats.norm.ppf(1.0 - per_reading / 2.0))
    sigma = math.sqrt(float(active_residuals @ active_residuals) / test_dof)
    t = stats.t.ppf(1.0 - per_reading / 2.0, test_dof - 1)
    return sigma, float(math.sqrt(test_dof) * t / math.sqrt(test_dof - 1 + t * t))


def _test_document(readings, per_reading, pope, sigma0, dof, largest, named) -> dict:
    """The document's "outlier_test": the statistic, its levels, whose sigma, the largest and how many named."""
    return {"statistic": "tau (Pope)" if pope else "w (Baarda)", "family_wise_level": OUTLIER_FAMILY_LEVEL,
            "level_per_reading": per_reading, "readings": readings,
            "sigma": f"the data's (sigma0 = {sigma0:.2f}, {dof} degrees of freedom)" if pope else "stated",
            "largest": largest, "named": len(named),
            "statement": (f"each r's normalised residual against the critical value of a {per_reading:.2g} level, "
                          f"so that a calibration without a blunder names one with a probability of "
                          f"{OUTLIER_FAMILY_LEVEL:.0%} (Sidak over {readings} readings)")}


def _reading(model, i, statistic, residual_mm, cofactor) -> dict:
    """A reading as the test names it: where it was read, its residual (model - measured), its estimated error
    (measured less what the other readings say it should be: -residual / q_ii, Baarda's), and its statistic."""
    bank, beta = model.labels[i]
    file, line = model.read_from[i]
    j = int(model.plate_index[i])
    return {"plate": j, "orientation_deg": model.orientations_deg[j], "file": file, "line": line, "bank": bank,
            "beta_deg": float(beta), "residual_mm": residual_mm, "error_mm": -residual_mm / cofactor,
            "w": statistic}
