"""Every source's share of the covariance of the certified figures (JCGM 100)."""

import math

import numpy as np

from .quantities import Quantity, region_95


class Propagation:
    """Every source's share of the covariance of figures g, from their sensitivity S = dg/dy to the weighted
    observations y (r, then the pseudo-observations), JCGM 100:

    - the adjustment's own sources (r random, tip repeatability, each plate's dome, pointing): S S', grown by
      sigma0^2 (Birge) when the residuals scatter more than the stated u allow; then with the fit's degrees of
      freedom;
    - stated inputs that the adjustment estimates but the residuals say nothing of (the calibrated angles,
      from the calibrator's certificate; the dome common to every plate): S S' at their stated size, never
      grown;
    - what r cannot see, each with its correlation structure: the comparator's scale and its temperature
      (one mode common to every r of every plate, and to the fiducial marks), the decentring bound (on
      the point of symmetry only);
    - where the plates disagree beyond their own uncertainties, the spread between them (a variance per
      figure, with the plates' degrees of freedom less one)."""

    ESTIMATED = ("r", "repeat", "flatness", "pointing")  # grown by the Birge ratio; the stated inputs never

    def __init__(self, model, options, scale, dof):
        self.scale, self.dof = scale, dof
        n_r = model.n_r
        start = n_r
        self.rows = {}
        for name, count in (("repeat", model.n_repeat), ("flatness", model.n_dome), ("platen", model.n_platen),
                            ("pointing", model.n_pointing), ("angles", model.n_angles)):
            self.rows[name] = slice(start, start + count)
            start += count
        self.rows["r"] = slice(0, n_r)
        self.estimated = np.zeros(model.n_obs, dtype=bool)
        for name in self.ESTIMATED + (("angles",) if options.method == "2.0" else ()):
            self.estimated[self.rows[name]] = True
        r = model.r_obs_mm / model.u_r_mm
        self.temperature_ppm = abs(options.expansion_ppm_per_k) * options.u_temperature_c
        self.scale_ppm = options.scale_ppm
        self.shares = {"scale": r[:, None] * self.scale_ppm * 1e-6,
                       "temperature": r[:, None] * self.temperature_ppm * 1e-6}
        # decentring's radial part 3 r (P1 x + P2 y) is a tip's pattern: it moves the point of symmetry by
        # 3 f^2 P; the stated bound |P| <= b / rho_max^2 may be reached in any direction: an error of that size
        # in an unknown direction (uniform on the circle) has u = 3 f^2 |P|max / sqrt(2) per axis, the largest
        # of any distribution on the disc whose direction is unknown (uniform on the disc gives / 2)
        tan_max = math.tan(math.radians(float(model.nominal_deg[-1])))
        self.u_decentring_mm = (3.0 * options.decentring_mm / tan_max**2
                                / (2.0 if options.method == "2.0" else math.sqrt(2.0)))
        # the plates' degrees of freedom less one, when the spread between them is budgeted (``compare_plates``)
        self.between_dof = None

    def covariance(self, sensitivity, *, scale_extra=None, temperature_extra=None, symmetry_rows=(), scales=None,
                   between=None):
        """(covariance, the adjustment's own (growable) share unscaled, each source's variances) of the figures;
        ``scales`` a Birge ratio per figure (default: the adjustment's), ``between`` a variance per figure."""
        on_r = sensitivity[:, self.rows["r"]]
        parts = {name: (sensitivity[:, rows] ** 2).sum(axis=1) for name, rows in self.rows.items()}
        own, stated = sensitivity[:, self.estimated], sensitivity[:, ~self.estimated]
        adjustment = own @ own.T
        scales = np.full(len(sensitivity), self.scale) if scales is None else np.asarray(scales)
        common = {}
        for name, extra in (("scale", scale_extra), ("temperature", temperature_extra)):
            shift = (on_r @ self.shares[name])[:, 0]
            common[name] = shift + (0.0 if extra is None else extra)
        decentring = np.zeros(len(sensitivity))
        decentring[list(symmetry_rows)] = self.u_decentring_mm
        between = np.zeros(len(sensitivity)) if between is None else np.asarray(between)
        covariance = (np.outer(scales, scales) * adjustment + stated @ stated.T
                      + np.outer(common["scale"], common["scale"])
                      + np.outer(common["temperature"], common["temperature"]) + np.diag(decentring**2 + between))
        parts |= {"scale": common["scale"] ** 2, "temperature": common["temperature"] ** 2,
                  "decentring": decentring**2, "between": between,
                  "discrepancy": (scales**2 - 1.0) * np.diag(adjustment)}
        return covariance, adjustment, parts

    def own_variance(self, sensitivity) -> np.ndarray:
        """Each figure's variance from the adjustment's own (growable) sources alone, unscaled."""
        return (sensitivity[:, self.estimated] ** 2).sum(axis=1)

    def effective_dof(self, variance, adjustment_variance, scale=None, dof=None, between=0.0):
        """Welch-Satterthwaite: the Birge-grown share is estimated from the data (nu = the fit's dof), the spread
        between plates from the plates (nu = plates - 1); every other source, and the adjustment's share when
        sigma0 <= 1, has infinite degrees of freedom."""
        scale = self.scale if scale is None else scale
        dof = self.dof if dof is None else dof
        terms = 0.0
        if scale > 1.0 and dof > 0:
            terms += (scale**2 * adjustment_variance) ** 2 / dof
        if between > 0 and self.between_dof:
            terms += between**2 / self.between_dof
        if terms <= 0:
            return None
        return float(variance**2 / terms)

    def quantities(self, values, sensitivity, *, scales=None, dofs=None, between=None, **shares):
        """The figures as Quantities, with their covariance, the adjustment's unscaled share and each
        source's variances."""
        covariance, adjustment, parts = self.covariance(sensitivity, scales=scales, between=between, **shares)
        n = len(values)
        scales = np.full(n, self.scale) if scales is None else scales
        dofs = np.full(n, self.dof) if dofs is None else dofs
        between = np.zeros(n) if between is None else between
        result = [Quantity(float(v), float(math.sqrt(max(covariance[i, i], 0.0))),
                           self.effective_dof(covariance[i, i], adjustment[i, i], scales[i], dofs[i], between[i]))
                  for i, v in enumerate(values)]
        return result, covariance, adjustment, parts

    def region(self, covariance, adjustment, rows) -> dict:
        block = covariance[np.ix_(rows, rows)]
        dofs = [self.effective_dof(covariance[i, i], adjustment[i, i]) for i in rows]
        finite = [d for d in dofs if d is not None]
        return region_95(block, min(finite) if finite else None)
