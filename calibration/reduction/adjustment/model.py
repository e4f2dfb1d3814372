"""The observation equations of METHOD.md part 2: the parameters, the predicted r, the certified figures."""

import math

import numpy as np

from ..coefficients import field_angles
from ..focal_length import cfl_shift_mm
from .geometry import RHO_SCALE_MM, angle_apart_deg, distort, radial_distortion, rotation, tilted_axis

# Three radial terms (rho^3, rho^5, rho^7) represent the lenses of aerial
# mapping cameras to well under a micrometre over 45 degrees (METHOD.md part 2).
RADIAL_TERMS = 3
# The 2-theta term 100 (e3 s^3 + e5 s^5) sin 2 theta: two coefficients.
ASYMMETRY_NAMES = ("e3", "e5")
# A calibration is separable into T and P when two orientations differ by more than this.
ORIENTATION_SLACK_DEG = 1e-6
# The imaginary step of complex-step differentiation: derivatives exact to rounding, with no cancellation.
COMPLEX_STEP = 1e-30


class Model:
    """The observation equations of METHOD.md part 2, evaluated for a batch of
    parameter vectors at once (rows of X, real or complex)."""

    def __init__(self, calibrator, plates, options, *, asymmetry: bool):
        self.u_r_mm = options.u_r_mm
        self.flatness_mm = options.flatness_mm
        self.platen_mm = options.platen_flatness_mm
        self.u_beta_rad = math.radians(options.u_beta_deg)
        self.u_center_mm = options.u_center_mm
        self.u_tip_rad = math.radians(options.u_tip_repeat_deg)
        self.asymmetry = asymmetry
        self.orientations_deg = tuple(orientation for orientation, _ in plates)
        self.separable = _separable(self.orientations_deg)
        self.n_plates = len(plates)
        observations, collimators = _observations(calibrator, plates)
        self._observe(observations, options.r_factor)
        self.nominal_deg = np.array(sorted({nominal for _, nominal in collimators}))
        self.field_deg = np.array(field_angles(options.field_angles_deg, self.nominal_deg))
        self._lay_out_parameters()
        self.columns = _certified_columns(len(self.nominal_deg), len(self.field_deg))

    def _observe(self, observations, r_factor):
        """Every measured r: where it was read, on which plate, of which collimator, at which azimuth."""
        beta_file, plate_index, collimator_index, azimuth, r_obs, labels, read = observations
        self.labels = tuple(labels)
        self.read_from = tuple(read)  # (file, line) of every r
        self.beta_file_rad = np.array(beta_file)
        self.plate_index = np.array(plate_index)
        self.collimator_index = np.array(collimator_index)
        self.cos_azimuth, self.sin_azimuth = np.cos(azimuth), np.sin(azimuth)
        self.r_factor = r_factor  # the correction to 20 degC, for the marks read on the same comparator
        self.r_obs_mm = np.array(r_obs) * r_factor
        self.n_r = len(r_obs)
        omega = np.radians(self.orientations_deg)
        # R_z(-omega): the camera turned counter-clockwise by omega (METHOD.md part 2).
        self.turn = np.array([[[math.cos(w), math.sin(w), 0.0], [-math.sin(w), math.cos(w), 0.0], [0.0, 0.0, 1.0]]
                              for w in omega])
        # sin 2 theta of each image's semi-diagonal in the camera (the 2-theta term is seen where it is not 0)
        camera_azimuth = np.array(azimuth) - omega[self.plate_index]
        self.asymmetry_observable = bool(np.max(np.abs(np.sin(2 * camera_azimuth))) > 0.5)

    def _lay_out_parameters(self):
        """The parameter vector: f, K1..K3, e3 and e5 (with the 2-theta term), T, P (when separable), then
        the parameters with pseudo-observations: each plate's tip departure (units of u_tip), each plate's
        emulsion dome (units of u_flatness), the dome common to every plate (units of u_platen), pointing
        errors (units of u_center), calibrated angles (corrections in units of u_beta). An input whose
        uncertainty is zero is held fixed, not estimated."""
        self.n_repeat = 2 * self.n_plates if self.u_tip_rad > 0 else 0
        self.n_dome = self.n_plates if self.flatness_mm > 0 else 0
        self.n_platen = 1 if self.platen_mm > 0 else 0
        self.n_pointing = 2 * self.n_plates if self.u_center_mm > 0 else 0
        self.n_angles = len(self.beta_file_rad) if self.u_beta_rad > 0 else 0
        self.i_k = 1
        self.i_e = self.i_k + RADIAL_TERMS
        self.i_t = self.i_e + (len(ASYMMETRY_NAMES) if self.asymmetry else 0)
        self.i_p = self.i_t + 2
        self.i_w = self.i_p + (2 if self.separable else 0)
        self.i_h = self.i_w + self.n_repeat
        self.i_g = self.i_h + self.n_dome
        self.i_c = self.i_g + self.n_platen
        self.i_z = self.i_c + self.n_pointing
        self.size = self.i_z + self.n_angles
        self.n_obs = self.n_r + self.size - self.i_w

    def rows_of(self, name: str) -> range:
        """The rows of one of the certified figures (``columns``) among them all."""
        column = self.columns[name]
        return range(column.start, column.stop) if isinstance(column, slice) else range(column, column + 1)

    @property
    def symmetry_rows(self):
        """The rows of the point of symmetry (x, y) among the certified figures, where it is determined."""
        return self.rows_of("symmetry") if self.separable else ()

    def start(self, starts) -> np.ndarray:
        """Starting values from Part 1: f = EFL_mean, T from d turned by +omega, P the rest, K from the curve."""
        x = np.zeros(self.size)
        f = float(np.mean([result.efl_mm for result in starts]))
        x[0] = f
        d = np.array([result.center_image_mm for result in starts]) / f  # fiducial frame, ~ tan of the tip
        in_calibrator = np.einsum("jab,ja->jb", self.turn[:, :2, :2], d)  # R_z(+omega) d
        tip = in_calibrator.mean(axis=0)
        x[self.i_t:self.i_t + 2] = tip
        if self.separable:
            x[self.i_p:self.i_p + 2] = (d - np.einsum("jab,b->ja", self.turn[:, :2, :2], tip)).mean(axis=0)
        # K from the plates' averaged curves, referred to their EFL: Delta(rho) = rho sum K_i x^2i.
        rho = np.concatenate([result.efl_mm * result.t[-1] for result in starts])
        curve = np.concatenate([result.averaged_mm for result in starts])
        x2 = (rho / RHO_SCALE_MM) ** 2
        basis = np.stack([rho * x2**i for i in range(1, RADIAL_TERMS + 1)], axis=1)
        x[self.i_k:self.i_e] = np.linalg.lstsq(basis, curve, rcond=None)[0]
        return x

    def widen(self, narrow_x: np.ndarray) -> np.ndarray:
        """The solution of the radial model as a start of this one: e3 = e5 = 0 inserted."""
        return np.insert(narrow_x, self.i_e, np.zeros(self.i_t - self.i_e))

    def parts(self, X):
        """The parameters of a batch X (B, size) by name."""
        batch = X.shape[0]
        zeros = np.zeros((batch, 2), dtype=X.dtype)
        per_plate = np.zeros((batch, self.n_plates, 2), dtype=X.dtype)
        pointing = (X[:, self.i_c:self.i_z].reshape(batch, self.n_plates, 2) * self.u_center_mm
                    if self.n_pointing else per_plate)
        repeat = (X[:, self.i_w:self.i_h].reshape(batch, self.n_plates, 2) * self.u_tip_rad
                  if self.n_repeat else per_plate)
        beta = self.beta_file_rad + (X[:, self.i_z:] * self.u_beta_rad if self.n_angles else 0.0)
        dome = X[:, self.i_h:self.i_g] * self.flatness_mm if self.n_dome else np.zeros((batch, self.n_plates))
        if self.n_platen:  # one dome for every plate, on top of each plate's own
            dome = dome + X[:, self.i_g:self.i_c] * self.platen_mm
        tip = X[:, self.i_t:self.i_t + 2]
        return {"f": X[:, 0], "k": X[:, self.i_k:self.i_e], "e": X[:, self.i_e:self.i_t], "tip": tip,
                "tips": tip[:, None, :] + repeat, "repeat": repeat, "dome": dome,
                "deviation": X[:, self.i_p:self.i_p + 2] if self.separable else zeros,
                "pointing": pointing, "beta": np.broadcast_to(beta, (batch, len(self.beta_file_rad)))}

    def _chain(self, p):
        """v = R_P R_z(-omega) R_Tj u for every plate, T_j its own tip: (B, plates, 3, 3)."""
        tips = p["tips"]
        batch = tips.shape[0]
        own = rotation(tips.reshape(-1, 2)).reshape(batch, self.n_plates, 3, 3)
        return np.einsum("bij,pjk,bpkl->bpil", rotation(p["deviation"]), self.turn, own)

    def central_images(self, X) -> np.ndarray:
        """Each plate's central image as pointed, relative to the point of symmetry: (B, plates, 2)."""
        p = self.parts(X)
        return self._central(p, self._chain(p))

    @staticmethod
    def _central(p, chain) -> np.ndarray:
        axis = chain[..., 2]  # the central collimator's ray u0 = (0, 0, 1) on every plate
        return distort(p["f"][:, None, None] * axis[..., :2] / axis[..., 2:], p["k"], p["e"]) + p["pointing"]

    def ppa(self, X) -> np.ndarray:
        """The principal point of autocollimation relative to the point of symmetry: (B, 2)."""
        p = self.parts(X)
        return p["f"][:, None] * tilted_axis(p["deviation"])

    def predicted_r_mm(self, X) -> np.ndarray:
        """r of every observation for each parameter vector of the batch: (B, n_r)."""
        p = self.parts(X)
        beta = p["beta"][:, self.collimator_index]
        u = np.stack([np.sin(beta) * self.cos_azimuth, np.sin(beta) * self.sin_azimuth, np.cos(beta)], axis=-1)
        chain = self._chain(p)
        v = np.einsum("bnij,bnj->bni", chain[:, self.plate_index], u)
        f = p["f"][:, None, None]
        images = distort(f * v[..., :2] / v[..., 2:], p["k"], p["e"])
        if self.n_dome or self.n_platen:
            # the emulsion's dome z = h (rho/f)^2 moves an image radially by -z tan beta' = -h rho^3 / f^3
            rho2 = (images * images).sum(axis=-1)
            images = images * (1.0 - p["dome"][:, self.plate_index] * rho2 / f[..., 0] ** 3)[..., None]
        offset = images - self._central(p, chain)[:, self.plate_index]
        return np.sqrt((offset * offset).sum(axis=-1))

    def residuals(self, X) -> np.ndarray:
        """Weighted residuals (model - observation) / u of the batch: r, then the pseudo-observations."""
        r = (self.predicted_r_mm(X) - self.r_obs_mm) / self.u_r_mm
        return np.concatenate([r, X[:, self.i_w:]], axis=1)

    def residuals_and_jacobian(self, x):
        """Residuals and their exact Jacobian by complex steps, in one batch of evaluations. Each r depends
        on one collimator's angle, and on one plate's pointing error, tip departure and dome: those columns
        are stepped together, a group at a time (Curtis, Powell and Reid), so the batch holds the few core
        parameters and a handful of groups rather than every parameter."""
        seeds, rows, columns, groups = self._jacobian_groups()
        X = np.tile(x.astype(complex), (1 + len(seeds), 1))
        X[1:] += 1j * COMPLEX_STEP * seeds
        r = self.predicted_r_mm(X)
        derivative = r[1:].imag / (COMPLEX_STEP * self.u_r_mm)  # (groups, n_r)
        jacobian = np.zeros((self.n_obs, self.size))
        jacobian[rows, columns] = derivative[groups, rows]
        # the pseudo-observations are the parameters themselves, in units of their u
        pseudo = np.arange(self.size - self.i_w)
        jacobian[self.n_r + pseudo, self.i_w + pseudo] = 1.0
        residuals = np.concatenate([(r[0].real - self.r_obs_mm) / self.u_r_mm, x[self.i_w:]])
        return residuals, jacobian

    def residuals_only(self, x) -> np.ndarray:
        return self.residuals(x[None, :])[0]

    def _jacobian_groups(self):
        """The complex steps (groups, size) and, for every nonzero of the r rows of the Jacobian, its row,
        column and group."""
        if getattr(self, "_groups", None) is not None:
            return self._groups
        n_r = self.n_r
        every = np.arange(n_r)
        seeds, rows, columns, groups = [], [], [], []

        def group(pairs):
            """A group of (column, the rows it moves)."""
            seed = np.zeros(self.size)
            for column, moved in pairs:
                seed[column] = 1.0
                rows.append(moved)
                columns.append(np.full(len(moved), column))
                groups.append(np.full(len(moved), len(seeds)))
            seeds.append(seed)

        for column in [*range(self.i_w), *range(self.i_g, self.i_c)]:  # f, K, e, T, P, the common dome: every r
            group([(column, every)])
        plates = [np.flatnonzero(self.plate_index == j) for j in range(self.n_plates)]
        for start, count, width in ((self.i_w, self.n_repeat, 2), (self.i_h, self.n_dome, 1),
                                    (self.i_c, self.n_pointing, 2)):
            for component in range(width if count else 0):
                group([(start + width * j + component, plates[j]) for j in range(self.n_plates)])
        if self.n_angles:
            group([(self.i_z + k, np.flatnonzero(self.collimator_index == k)) for k in range(self.n_angles)])
        self._groups = (np.array(seeds), np.concatenate(rows), np.concatenate(columns), np.concatenate(groups))
        return self._groups

    def certified(self, X, criterion: str) -> np.ndarray:
        """The certified figures of each parameter vector of the batch (real), as the columns of
        ``self.columns``: CFL, f, the distortion referred to the CFL at every nominal angle, the point
        of symmetry (x, y) relative to the PPA, |T| in radians, the distortion at every field angle,
        the coefficients K0..K3 of the polynomial in rho at the CFL, T's components (rad), the 2-theta
        term's amplitude 100 (e3 s^3 + e5 s^5) at every field angle (zero without it), and e3, e5."""
        p = self.parts(X)
        t = np.tan(np.radians(self.nominal_deg))
        f = p["f"][:, None]
        rho = f * t  # the untipped, undeviated camera's ideal image radius at the nominal angle
        curve = radial_distortion(rho, p["k"])  # referred to f
        shift = cfl_shift_mm(curve, np.broadcast_to(t, curve.shape), criterion)
        distortion = curve + shift[:, None] * t
        ppa = f * tilted_axis(p["deviation"])
        t_field = np.tan(np.radians(self.field_deg))
        at_field = radial_distortion(f * t_field, p["k"]) + shift[:, None] * t_field
        # With rho_c = CFL tan beta and s = f / CFL: Delta r = (s - 1) rho_c + Delta(s rho_c), so
        # K0 = s - 1 and K_i = s^(2i+1) k_i / RHO_SCALE^(2i), exactly.
        s = f / (f - shift[:, None])
        powers = np.arange(1, RADIAL_TERMS + 1)
        higher = s ** (2 * powers + 1) * p["k"] / RHO_SCALE_MM ** (2 * powers)
        e = p["e"] if self.asymmetry else np.zeros((X.shape[0], len(ASYMMETRY_NAMES)))
        asymmetry = radial_distortion(f * t_field, e)  # rho x^2 (e3 + e5 x^2) = 100 (e3 s^3 + e5 s^5)
        return np.column_stack([p["f"] - shift, p["f"], distortion, -ppa, np.hypot(*p["tip"].T), at_field,
                                s - 1.0, higher, p["tip"], asymmetry, e])


def _separable(orientations_deg) -> bool:
    """Whether the plates span two orientations, so that the set-up's tip T and the camera's deviation P part."""
    distinct = []
    for orientation in orientations_deg:
        if all(angle_apart_deg(orientation, seen) > ORIENTATION_SLACK_DEG for seen in distinct):
            distinct.append(orientation)
    return len(distinct) >= 2


def _observations(calibrator, plates):
    """Every measured r of every plate, in the order of the plates, their r-tables and banks: (file angle of
    each collimator in radians, then per r its plate, its collimator, its bank's azimuth in radians, r, its
    (bank, nominal angle) and its (file, line)), and each collimator's row among the file angles."""
    collimators: dict[tuple[str, float], int] = {}
    beta_file, plate_index, collimator_index, azimuth, r_obs, labels, read = [], [], [], [], [], [], []
    for j, (_, tables) in enumerate(plates):
        for table in tables:
            for side, values, lines in ((0, table.r_first_mm, table.lines_first),
                                        (1, table.r_second_mm, table.lines_second)):
                bank = calibrator.bank(table.banks[side])
                for nominal, r, line in zip(table.beta_nominal_deg, values, lines or (None,) * len(values)):
                    key = (bank.name, nominal)
                    if key not in collimators:
                        collimators[key] = len(beta_file)
                        beta_file.append(math.radians(bank.calibrated_angle_deg(nominal)))
                    plate_index.append(j)
                    collimator_index.append(collimators[key])
                    azimuth.append(math.radians(bank.azimuth_deg))
                    r_obs.append(r)
                    labels.append(key)
                    read.append((table.source, line))
    return (beta_file, plate_index, collimator_index, azimuth, r_obs, labels, read), collimators


def _certified_columns(n: int, m: int) -> dict:
    """The columns of ``Model.certified`` with n nominal and m field angles."""
    return {"cfl": 0, "f": 1, "distortion": slice(2, 2 + n), "symmetry": slice(2 + n, 4 + n),
            "epsilon": 4 + n, "field": slice(5 + n, 5 + n + m),
            "coefficients": slice(5 + n + m, 6 + n + m + RADIAL_TERMS),
            "tip": slice(6 + n + m + RADIAL_TERMS, 8 + n + m + RADIAL_TERMS),
            "asymmetry": slice(8 + n + m + RADIAL_TERMS, 8 + n + 2 * m + RADIAL_TERMS),
            "asymmetry_coefficients": slice(8 + n + 2 * m + RADIAL_TERMS, 10 + n + 2 * m + RADIAL_TERMS)}
