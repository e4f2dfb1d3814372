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
        tables.append(rtable(first, second, angles, r))
    return tables


def rtable(first: str, second: str, angles, r) -> RTable:
    """The r-table of a diameter, as the long layout's lines would number it."""
    n = len(angles)
    return RTable(
        source=f"{first}-{second}.csv", banks=(first, second), beta_nominal_deg=angles,
        r_first_mm=r[0], r_second_mm=r[1],
        lines_first=tuple(range(2, 2 + n)), lines_second=tuple(range(2 + n, 2 + 2 * n)),
    )


def direction(angle_deg: float, azimuth_deg: float) -> np.ndarray:
    """The unit vector at ``angle_deg`` from +z toward ``azimuth_deg``."""
    a, b = math.radians(angle_deg), math.radians(azimuth_deg)
    return np.array([math.sin(a) * math.cos(b), math.sin(a) * math.sin(b), math.cos(a)])


def turn_about_z(angle_deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class CalibrationSetup:
    """A whole calibration, simulated: a tip of the set-up (calibrator frame), a
    camera-fixed deviation (fiducial frame), a lens with radial distortion about
    its point of symmetry, and per plate an orientation and a pointing error of
    the central image. ``true_angles`` maps (bank, nominal) to the collimators'
    true angles, which may differ from the calibrator file's."""

    def __init__(self, f_mm, distortion, *, tip_deg=0.0, tip_azimuth_deg=0.0, deviation_deg=0.0,
                 deviation_azimuth_deg=0.0, asymmetry=None, decentring=(0.0, 0.0)):
        self.f_mm = f_mm
        self.distortion = distortion
        # the lens's decentring (Brown-Conrady P1, P2, 1/mm): dx = P1 (rho^2 + 2 x^2) + 2 P2 x y,
        # dy = 2 P1 x y + P2 (rho^2 + 2 y^2), about the point of symmetry in the camera
        self.decentring = decentring
        # a lens whose diameters differ: asymmetry(rho) sin 2 theta added to the radial distortion,
        # theta the ideal image's azimuth about the point of symmetry in the camera
        self.asymmetry = asymmetry
        self.tip = rotation_taking_z_to(direction(tip_deg, tip_azimuth_deg))
        self.deviation = rotation_taking_z_to(direction(deviation_deg, deviation_azimuth_deg))
        self.tip_deg = tip_deg
        self.deviation_deg, self.deviation_azimuth_deg = deviation_deg, deviation_azimuth_deg

    def _lens(self, q: np.ndarray) -> np.ndarray:
        """Ideal images q (n, 2) about the point of symmetry, displaced by the lens."""
        rho = np.hypot(q[:, 0], q[:, 1])
        factor = np.ones_like(rho)
        moved = rho > 0
        shift = np.array([self.distortion(float(r)) for r in rho[moved]])
        if self.asymmetry is not None:
            theta = np.arctan2(q[moved, 1], q[moved, 0])
            shift = shift + np.array([self.asymmetry(float(r)) for r in rho[moved]]) * np.sin(2 * theta)
        factor[moved] = 1.0 + shift / rho[moved]
        moved_q = q * factor[:, None]
        p1, p2 = self.decentring
        if p1 or p2:
            x, y = q[:, 0], q[:, 1]
            rho2 = x * x + y * y
            moved_q = moved_q + np.stack([p1 * (rho2 + 2 * x * x) + 2 * p2 * x * y,
                                          2 * p1 * x * y + p2 * (rho2 + 2 * y * y)], axis=1)
        return moved_q

    def image(self, u: np.ndarray, orientation_deg: float, tip_departure=None) -> np.ndarray:
        return self.images(np.asarray(u, dtype=float)[None, :], orientation_deg, tip_departure)[0]

    def images(self, u: np.ndarray, orientation_deg: float, tip_departure=None, dome_mm=0.0) -> np.ndarray:
        """Images of many directions u (n, 3) -> (n, 2). ``tip_departure`` is a small rotation (3, 3) of the
        set-up for this plate alone; ``dome_mm`` the plate's emulsion dome h: the emulsion stands
        z = h (rho/f)^2 off the focal plane, so the ray, at tan(beta') = rho/f, meets it displaced
        radially by -z rho/f."""
        tip = self.tip if tip_departure is None else tip_departure @ self.tip
        v = u @ (self.deviation @ turn_about_z(-orientation_deg) @ tip).T
        images = self._lens(self.f_mm * v[:, :2] / v[:, 2:])
        if dome_mm:
            rho = np.hypot(images[:, 0], images[:, 1])
            images = images * (1.0 - dome_mm * (rho / self.f_mm) ** 2 / self.f_mm)[:, None]
        return images

    def expose_central(self, orientation_deg, tip_departure_deg=(0.0, 0.0), dome_mm=0.0) -> np.ndarray:
        """The plate's central image about the point of symmetry, before pointing: as ``expose`` makes it."""
        return self.images(np.array([[0.0, 0.0, 1.0]]), orientation_deg, self._departure(tip_departure_deg),
                           dome_mm)[0]

    @staticmethod
    def _departure(tip_departure_deg):
        if not any(tip_departure_deg):
            return None
        dx, dy = (math.radians(v) for v in tip_departure_deg)
        return rotation_taking_z_to(direction(math.degrees(math.hypot(dx, dy)), math.degrees(math.atan2(dy, dx))))

    def expose(self, calibrator, orientation_deg, *, true_angles=None, pointing_mm=(0.0, 0.0),
               noise_mm=0.0, rng=None, tip_departure_deg=(0.0, 0.0), dome_mm=0.0, scale=0.0) -> list[RTable]:
        """The r-tables of one plate. Besides noise: the plate's own tip departure (x, y components, degrees,
        calibrator frame) from the set-up's, its emulsion dome, and the comparator's scale error (r x (1 + s))."""
        departure = self._departure(tip_departure_deg)
        central = self.expose_central(orientation_deg, tip_departure_deg, dome_mm) + np.asarray(pointing_mm)
        tables = []
        for first, second in calibrator.diameters:
            banks = [calibrator.bank(first), calibrator.bank(second)]
            angles = tuple(c.beta_nominal_deg for c in banks[0].collimators)
            r = []
            for bank in banks:
                true = [(true_angles or {}).get((bank.name, beta), bank.calibrated_angle_deg(beta)) for beta in angles]
                images = self.images(np.array([direction(t, bank.azimuth_deg) for t in true]), orientation_deg,
                                     departure, dome_mm)
                values = np.hypot(*(images - central).T) * (1.0 + scale)
                if noise_mm:  # one draw per image, in the order of the images
                    values = values + np.array([rng.normal(0.0, noise_mm) for _ in angles])
                r.append(tuple(float(value) for value in values))
            tables.append(rtable(first, second, angles, r))
        return tables

    def true_figures(self, nominal_deg, criterion="balanced") -> dict:
        """What a certificate should state: CFL and distortion at the nominal angles
        (untipped, undeviated camera), the point of symmetry relative to the PPA."""
        from scipy.optimize import linprog

        t = np.tan(np.radians(nominal_deg))
        rho = np.array([self.f_mm * ti + self.distortion(self.f_mm * ti) for ti in t])
        if criterion == "least-squares":
            cfl = float(rho @ t / (t @ t))
        else:  # minimise z subject to |rho - F t| <= z, as a linear programme in (F, z)
            a = np.vstack([np.column_stack([-t, -np.ones_like(t)]), np.column_stack([t, -np.ones_like(t)])])
            b = np.concatenate([-rho, rho])
            cfl = float(linprog([0.0, 1.0], A_ub=a, b_ub=b, bounds=[(None, None), (0, None)]).x[0])
        axis = self.deviation @ np.array([0.0, 0.0, 1.0])
        ppa = self.f_mm * axis[:2] / axis[2]
        return {"cfl_mm": cfl, "distortion_mm": rho - cfl * t, "point_of_symmetry_mm": -ppa,
                "epsilon_deg": self.tip_deg}


def asymmetric_term(e3, e5=0.0, scale_mm=100.0):
    """The amplitude of a 2-theta term: 100 (e3 s^3 + e5 s^5), s = rho / scale_mm."""
    def amplitude(rho):
        s = rho / scale_mm
        return scale_mm * (e3 * s**3 + e5 * s**5)
    return amplitude


def polynomial_lens(k1, k2=0.0, k3=0.0, scale_mm=100.0):
    """Delta(rho) = rho (k1 x^2 + k2 x^4 + k3 x^6), x = rho / scale_mm."""
    def distortion(rho):
        x2 = (rho / scale_mm) ** 2
        return rho * x2 * (k1 + x2 * (k2 + x2 * k3))
    return distortion


# A camera's fiducial marks in its own fiducial frame (mm): the collimation marks A and B on the
# x axis, C and D on a line through the origin 90 degrees and 20 seconds from it (a real camera's
# lines are square within a minute or so), corner marks near the format's corners.
SQUARENESS_DEG = 90.0 + 20.0 / 3600
FIDUCIAL_MARKS_MM = {
    "A": (113.002, 0.0), "B": (-112.998, 0.0),
    "C": (113.001 * math.cos(math.radians(SQUARENESS_DEG)), 113.001 * math.sin(math.radians(SQUARENESS_DEG))),
    "D": (-112.997 * math.cos(math.radians(SQUARENESS_DEG)), -112.997 * math.sin(math.radians(SQUARENESS_DEG))),
    "1": (-109.996, -110.003), "2": (110.004, 109.998), "3": (-110.001, 110.002), "4": (109.999, -110.001),
}


def fiducial_file(setup: CalibrationSetup, orientation_deg, *, symmetry_mm, marks_mm=FIDUCIAL_MARKS_MM,
                  placement_deg=0.0, shift_mm=(0.0, 0.0), mirrored=False, pointing_mm=(0.0, 0.0),
                  noise_mm=0.0, rng=None, central=True, central_image_mm=None, scale=0.0):
    """The fiducial file of a plate: its marks and central image as a comparator reads them. The point
    of symmetry sits at ``symmetry_mm`` in the fiducial frame; the plate lies on the comparator turned by
    ``placement_deg``, shifted, and read from the other side if ``mirrored``. The marks carry pointing noise;
    the central image is pointed as for the r-tables (``pointing_mm``, as given to ``expose``), at
    ``central_image_mm`` from the point of symmetry when the plate's exposure moved it (its own tip). The
    comparator's scale error ``scale`` multiplies every coordinate it reads."""
    from calibration.reduction import FiducialFile

    c, s = math.cos(math.radians(placement_deg)), math.sin(math.radians(placement_deg))
    turn = np.array([[c, -s], [s, c]]) @ np.diag([1.0, -1.0 if mirrored else 1.0])

    def on_comparator(point):
        return (turn @ np.asarray(point, dtype=float) + np.asarray(shift_mm)) * (1.0 + scale)

    points = []
    for name, mark in marks_mm.items():
        measured = on_comparator(mark) + (rng.normal(0.0, noise_mm, 2) if noise_mm else 0.0)
        points.append((name, float(measured[0]), float(measured[1])))
    if central:
        image = (setup.image(np.array([0.0, 0.0, 1.0]), orientation_deg) if central_image_mm is None
                 else np.asarray(central_image_mm)) + np.asarray(pointing_mm)
        points.append(("central", *(float(v) for v in on_comparator(np.asarray(symmetry_mm) + image))))
    return FiducialFile(source=f"fiducials-{orientation_deg:g}.csv",
                        points=tuple((name, x, y, line) for line, (name, x, y) in enumerate(points, start=2)))


def true_ppa_in_fiducial_frame(setup: CalibrationSetup, symmetry_mm) -> np.ndarray:
    """The PPA in the fiducial frame: the point of symmetry plus the camera-fixed deviation's image."""
    axis = setup.deviation @ np.array([0.0, 0.0, 1.0])
    return np.asarray(symmetry_mm) + setup.f_mm * axis[:2] / axis[2]
