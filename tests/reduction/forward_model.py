"""An exact forward model of a multicollimator exposure, for tests.

A camera of focal length f with a radially symmetric lens is tipped by
epsilon so that the central collimator's image falls f tan(epsilon) from the
principal point, in the direction ``tip_azimuth_deg`` of the fiducial frame.
Every collimator is a direction; its image is the exact central projection of
that direction after the rotation, displaced radially by the lens's
distortion about the principal point. r is the exact distance from the
central image. Nothing here uses the method under test.
"""

import math

import numpy as np

from calibration.reduction import RTable


def rotation_taking_z_to(direction: np.ndarray) -> np.ndarray:
    """The rotation about the axis z x u that takes +z onto the unit vector u."""
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, direction)
    sin_angle = np.linalg.norm(axis)
    if sin_angle < 1e-15:
        return np.eye(3)
    axis /= sin_angle
    cos_angle = float(np.dot(z, direction))
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + sin_angle * k + (1 - cos_angle) * (k @ k)


class TippedCamera:
    def __init__(self, f_mm, epsilon_deg=0.0, tip_azimuth_deg=0.0, distortion=None):
        self.f_mm = f_mm
        eps = math.radians(epsilon_deg)
        phi = math.radians(tip_azimuth_deg)
        self.rotation = rotation_taking_z_to(np.array([math.sin(eps) * math.cos(phi),
                                                       math.sin(eps) * math.sin(phi), math.cos(eps)]))
        self.distortion = distortion or (lambda rho: 0.0)

    def image(self, beta_deg, azimuth_deg):
        """Image (x, y) in mm from the principal point of the collimator at field
        angle beta whose untipped image falls at ``azimuth_deg`` (fiducial frame)."""
        b, a = math.radians(beta_deg), math.radians(azimuth_deg)
        v = self.rotation @ np.array([math.sin(b) * math.cos(a), math.sin(b) * math.sin(a), math.cos(b)])
        p = self.f_mm * v[:2] / v[2]
        rho = float(np.hypot(*p))
        return p if rho == 0 else p * (1.0 + self.distortion(rho) / rho)

    def central_image(self):
        return self.image(0.0, 0.0)

    def r_mm(self, beta_deg, azimuth_deg):
        return float(np.hypot(*(self.image(beta_deg, azimuth_deg) - self.central_image())))


def expose(camera: TippedCamera, calibrator, orientation_deg=0.0) -> list[RTable]:
    """The r-tables of a plate exposed on ``calibrator`` at ``orientation_deg``."""
    tables = []
    for first, second in calibrator.diameters:
        banks = [calibrator.bank(first), calibrator.bank(second)]
        angles = tuple(c.beta_nominal_deg for c in banks[0].collimators)
        r = [
            tuple(camera.r_mm(bank.calibrated_angle_deg(beta), bank.azimuth_deg - orientation_deg) for beta in angles)
            for bank in banks
        ]
        n = len(angles)
        tables.append(RTable(
            source=f"{first}-{second}.csv", banks=(first, second), beta_nominal_deg=angles,
            r_first_mm=r[0], r_second_mm=r[1],
            lines_first=tuple(range(2, 2 + n)), lines_second=tuple(range(2 + n, 2 + 2 * n)),
        ))
    return tables
