"""The least-squares solution, its linearisation at the solution, and the model check."""

import math

import numpy as np
from scipy import optimize, stats

from .model import Model

# The chi-squared test of the model: it fails, and the adjustment's own share grows, below this p value.
MODEL_CHECK_LEVEL = 0.01


def solve(model: Model, start: np.ndarray):
    """The least-squares solution, with the Jacobian there. Tolerances near double
    precision: on noise-free data scipy's defaults stop micrometres early."""
    fit = optimize.least_squares(model.residuals_only, start, jac=lambda x: model.residuals_and_jacobian(x)[1],
                                 method="lm", x_scale="jac", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=200)
    if fit.status <= 0 or not np.all(np.isfinite(fit.x)):
        raise ValueError("the adjustment did not converge: check the plates' orientations and r-tables")
    residuals, jacobian = model.residuals_and_jacobian(fit.x)
    return fit.x, residuals, jacobian


def linearised(model, solution, criterion):
    """What the propagation needs of a solution: the gain d(theta)/d(weighted observation), from the
    covariance root R (cov = R R'), the certified figures and their sensitivity to the observations."""
    x, _, jacobian = solution
    _, singular, vt = np.linalg.svd(jacobian, full_matrices=False)
    if singular[-1] <= singular[0] * 1e-12:
        raise ValueError("the plates do not determine the camera: the adjustment's normal equations are singular")
    covariance_root = vt.T / singular
    gain = covariance_root @ covariance_root.T @ jacobian.T
    values = model.certified(x[None, :], criterion)[0]
    sensitivity = _gradient(model, x, covariance_root, criterion) @ gain
    return gain, values, sensitivity


def fit_statistics(model, residuals):
    """(dof, chi2, sigma0, p value, Birge ratio): a model check that passes leaves the stated (a priori)
    uncertainties, with infinite degrees of freedom; one that fails (p < 1 %) grows the adjustment's own share
    by the data's scatter, the Birge ratio sigma0, estimated with the fit's degrees of freedom (JCGM 100 G.4).
    Scaling whenever sigma0 > 1 would widen the intervals of every second calibration that agrees with its
    model."""
    dof = len(residuals) - model.size
    chi2 = float(residuals @ residuals)
    return dof, chi2, *model_check(chi2, dof)


def model_check(chi2: float, dof: int) -> tuple[float, float, float]:
    """(sigma0, p value, Birge ratio) of a chi-squared on ``dof`` degrees of freedom: the ratio is sigma0
    where the check fails (p below MODEL_CHECK_LEVEL) and sigma0 > 1, else 1."""
    sigma0 = math.sqrt(chi2 / dof) if dof > 0 else float("nan")
    p_value = float(stats.chi2.sf(chi2, dof)) if dof > 0 else float("nan")
    scale = sigma0 if dof > 0 and p_value < MODEL_CHECK_LEVEL and sigma0 > 1.0 else 1.0
    return sigma0, p_value, scale


def _gradient(model, x, covariance_root, criterion) -> np.ndarray:
    """d(certified figure) / d(parameter) by central differences, a thousandth of a
    standard deviation wide: the balanced CFL is piecewise linear, not differentiable."""
    width = 1e-3 * np.sqrt((covariance_root**2).sum(axis=1))
    steps = np.diag(np.where(width > 0, width, 1e-9))
    # Only f, K, e, T and P enter the certified figures.
    used = slice(0, model.i_w)
    plus = model.certified(x + steps[used], criterion)
    minus = model.certified(x - steps[used], criterion)
    gradient = np.zeros((plus.shape[1], model.size))
    gradient[:, used] = ((plus - minus) / (2 * np.diag(steps)[used])[:, None]).T
    return gradient
