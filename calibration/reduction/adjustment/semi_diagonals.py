"""The distortion along each semi-diagonal of the camera, as its images measured it."""

import math

import numpy as np


def semi_diagonal_figures(model, residuals, jacobian, gain, sensitivity, values, propagation) -> tuple:
    """The distortion at the field angles along each semi-diagonal of the camera, as its images measured it,
    and their mean: the certified curve plus the 2-theta term at that azimuth (when used) plus that
    semi-diagonal's own departure from the model (its residuals r(measured) - r(model), interpolated in beta
    between its collimators, zero at the axis; the mean of the plates that put a bank there). Each is a linear
    function of the observations, so its uncertainty comes by the same propagation as the certified figures:
    S = D(beta; theta) - u_r sum c_i eps_i, with eps the weighted residuals, dS/dy = dD/dy - u_r c'(J gain - I)."""
    n_r = model.n_r
    field, asymmetry = model.columns["field"], model.columns["asymmetry"]
    lines = _semi_diagonals(model)
    # d(eps) / d(weighted observation) for the r rows: J gain - I
    d_eps = jacobian[:n_r] @ gain
    d_eps[:, :n_r] -= np.eye(n_r)

    def figure(c, sin_2theta):
        value = values[field] + sin_2theta * values[asymmetry] - model.u_r_mm * (c @ residuals[:n_r])
        rows = sensitivity[field] + sin_2theta * sensitivity[asymmetry] - model.u_r_mm * (c @ d_eps)
        quantities, *_ = propagation.quantities(value, rows)
        return [{"beta_deg": float(beta), "mm": q.to_dict()} for beta, q in zip(model.field_deg, quantities)]

    entries = [{"azimuth_deg": float(a), "measured_by": banks, "certified": model.asymmetry,
                "distortion": figure(c, math.sin(math.radians(2 * a)) if model.asymmetry else 0.0)}
               for a, (c, banks) in lines.items()]
    mean = sum(c for c, _ in lines.values()) / len(lines)
    entries.append({"azimuth_deg": None, "measured_by": "mean of the semi-diagonals", "certified": False,
                    "distortion": figure(mean, 0.0)})
    return tuple(entries)


def _semi_diagonals(model) -> dict:
    """Each semi-diagonal of the camera, by its azimuth in the camera (degrees): the coefficients c
    (n_field, n_r) that give its departure at every field angle from the residuals, the mean over the plates
    that put a bank there, and which banks of which plates they are."""
    azimuth = np.degrees(np.arctan2(model.sin_azimuth, model.cos_azimuth))
    camera_azimuth = np.round((azimuth - np.asarray(model.orientations_deg)[model.plate_index]) % 360.0, 6) % 360.0
    nominal = np.array([label[1] for label in model.labels])
    lines = {}
    for a in sorted(set(camera_azimuth)):
        mine = np.flatnonzero(camera_azimuth == a)
        plates = sorted(set(model.plate_index[mine]))
        c = np.zeros((len(model.field_deg), model.n_r))
        for j in plates:
            rows = [i for i in mine if model.plate_index[i] == j]
            rows.sort(key=lambda i: nominal[i])
            _add_interpolation(c, rows, nominal, model.field_deg, len(plates))
        banks = [{"orientation_deg": model.orientations_deg[j],
                  "bank": next(model.labels[i][0] for i in mine if model.plate_index[i] == j)} for j in plates]
        lines[a] = (c, banks)
    return lines


def _add_interpolation(c, rows, nominal, field_deg, plates: int):
    """Add to c the weights that interpolate one plate's residuals on a semi-diagonal (``rows``, by angle)
    linearly in beta at every field angle, zero at the axis, over the number of plates that measured it."""
    angles = np.array([0.0] + [nominal[i] for i in rows])
    for k, beta in enumerate(field_deg):
        upper = min(int(np.searchsorted(angles, beta)), len(angles) - 1)
        lower = max(upper - 1, 0)
        span = angles[upper] - angles[lower]
        weight_upper = 1.0 if span == 0 else (beta - angles[lower]) / span
        for index, weight in ((upper, weight_upper), (lower, 1.0 - weight_upper)):
            if index > 0 and weight:
                c[k, rows[index - 1]] += weight / plates
