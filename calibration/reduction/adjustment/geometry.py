"""Rotations and the lens's distortion, analytic so that they take complex steps; angles apart."""

import math

import numpy as np

# Image radii are scaled by 100 mm in the distortion polynomial, so that
# K1..K3 are of like size and the normal equations stay well conditioned.
RHO_SCALE_MM = 100.0
# sin(e)/e = sum (-s)^k / (2k+1)! and (1 - cos e)/e^2 = sum (-s)^k / (2k+2)!, s = e^2: eight terms reach
# double precision for any tip below several degrees.
_SIN_SERIES = tuple(1.0 / math.factorial(2 * k + 1) for k in range(8))
_COS_SERIES = tuple(1.0 / math.factorial(2 * k + 2) for k in range(8))


def rotation(tip) -> np.ndarray:
    """The rotation that takes +z toward azimuth psi by the angle e, for tip = e (cos psi, sin psi):
    (B, 2) -> (B, 3, 3). Rodrigues' formula R = I + a K + b K^2, K the cross-product matrix of the axis
    (-ay, ax, 0) times e, with a = sin(e)/e and b = (1 - cos e)/e^2 as power series in e^2, so that it is
    analytic at e = 0 and takes complex steps."""
    ax, ay = tip[:, 0], tip[:, 1]
    s = ax * ax + ay * ay
    a = np.zeros_like(s)
    b = np.zeros_like(s)
    for sin_term, cos_term in zip(reversed(_SIN_SERIES), reversed(_COS_SERIES)):  # Horner
        a = a * -s + sin_term
        b = b * -s + cos_term
    result = np.empty(tip.shape[:-1] + (3, 3), dtype=np.result_type(tip, float))
    bxy = -b * ax * ay
    result[:, 0, 0], result[:, 0, 1], result[:, 0, 2] = 1.0 - b * ax * ax, bxy, a * ax
    result[:, 1, 0], result[:, 1, 1], result[:, 1, 2] = bxy, 1.0 - b * ay * ay, a * ay
    result[:, 2, 0], result[:, 2, 1], result[:, 2, 2] = -a * ax, -a * ay, 1.0 - b * s
    return result


def tilted_axis(tip) -> np.ndarray:
    """(tan e cos psi, tan e sin psi): where the rotated +z meets the plane z = 1."""
    axis = rotation(tip)[..., 2]
    return axis[:, :2] / axis[:, 2:]


def radial_distortion(rho, k) -> np.ndarray:
    """Delta(rho) = rho (K1 x^2 + K2 x^4 + K3 x^6), x = rho / RHO_SCALE_MM."""
    x2 = (rho / RHO_SCALE_MM) ** 2
    factor = np.zeros_like(rho)
    for i in range(k.shape[-1] - 1, -1, -1):
        factor = (factor + k[:, i, None]) * x2
    return rho * factor


def distort(q, k, e=None) -> np.ndarray:
    """Ideal images q (B, ..., 2) moved radially about the point of symmetry: q (1 + Delta(rho, theta) / rho),
    Delta the radial polynomial plus, with e = (e3, e5), the 2-theta term 100 (e3 s^3 + e5 s^5) sin 2 theta,
    s = rho / 100: over rho it is 2 q_x q_y (e3 + e5 x^2) / 100^2, a polynomial in q (analytic, no square root)."""
    x2 = (q * q).sum(axis=-1) / RHO_SCALE_MM**2
    factor = np.zeros_like(x2)
    shape = (k.shape[0],) + (1,) * (x2.ndim - 1)
    for i in range(k.shape[-1] - 1, -1, -1):
        factor = (factor + k[:, i].reshape(shape)) * x2
    if e is not None and e.shape[-1]:
        factor = factor + 2.0 * q[..., 0] * q[..., 1] / RHO_SCALE_MM**2 * (
            e[:, 0].reshape(shape) + e[:, 1].reshape(shape) * x2)
    return q * (1.0 + factor)[..., None]


def angle_apart_deg(a: float, b: float) -> float:
    """How far apart two directions are (degrees, 0 to 180)."""
    difference = (a - b) % 360.0
    return min(difference, 360.0 - difference)
