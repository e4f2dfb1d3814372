"""The certified camera model in the customer's software: OpenCV, COLMAP and Agisoft Metashape.

The certificate's model (METHOD.md part 2) maps an ideal direction to its image
in the fiducial frame (mm): ``q = f (X / Z, Y / Z)`` about the point of symmetry,
moved radially by ``Delta(rho)``. The targets map the same directions to pixels
with other units, normalisations, numbers of terms and conventions, so each is
*fitted*, not copied: a grid of ideal directions over the format is imaged with
the certified model, the target's own equations are fitted to those images by
least squares, and the fit's RMS and largest residual (pixels) are stated.

The image: ``width x height`` pixels of ``pixel_mm``, its centre on the
fiducial centre FC, columns along +x (toward A), rows along -y (fiducial y is
up, image rows go down). The principal point of every target is the point of
symmetry, the model's centre of projection and of distortion; the camera-fixed
deviation that separates the PPA from it is a rotation of the camera, which the
exterior orientation the software estimates takes up. Pixel conventions: OpenCV
puts the centre of the first pixel at (0, 0); COLMAP and Metashape at (0.5, 0.5),
and Metashape measures cx, cy from the image centre.
"""

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import optimize

GRID_POINTS = 41  # per side of the format: 1681 directions
# A pixel this size or smaller would make an image of more than a gigapixel per 230 mm side.
MIN_PIXEL_MM = 0.001
MAX_PIXEL_MM = 1.0
# COLMAP's OPENCV model has two radial terms; when they miss the certified model by more
# than this, FULL_OPENCV (three radial terms, its rational ones zero) is written instead.
COLMAP_OPENCV_MAX_PX = 0.01


@dataclass(frozen=True)
class CertifiedLens:
    """What the certified document says of the lens: f, the radial coefficients (rho scaled by
    ``rho_scale_mm``), the point of symmetry in the fiducial frame, and the format."""

    principal_distance_mm: float
    radial: tuple[float, ...]
    rho_scale_mm: float
    symmetry_mm: tuple[float, float]
    width_mm: float
    height_mm: float
    max_angle_deg: float

    @classmethod
    def from_document(cls, document: dict, *, width_mm: float, height_mm: float) -> "CertifiedLens":
        """From ``adjust_calibration(...).to_dict()`` with fiducials; ValueError without them."""
        fiducials = document.get("fiducials")
        if not fiducials or not (fiducials.get("point_of_symmetry_mm") or fiducials.get("ppa_mm")):
            raise ValueError("the certificate places no point of symmetry in the fiducial frame (no fiducial "
                             "file with the central image): the principal point's place in the image is unknown")
        # one orientation: the PPA, stated at the point of symmetry (the document says so)
        point = fiducials.get("point_of_symmetry_mm") or fiducials["ppa_mm"]
        model = document["distortion_model"]
        return cls(principal_distance_mm=document["principal_distance_mm"]["value"],
                   radial=tuple(model["coefficients"]), rho_scale_mm=model["rho_scale_mm"],
                   symmetry_mm=(point["x"]["value"], point["y"]["value"]), width_mm=width_mm, height_mm=height_mm,
                   max_angle_deg=max(row["beta_deg"] for row in document["distortion"]))

    def image_mm(self, directions: np.ndarray) -> np.ndarray:
        """Directions (n, 2) as (X / Z, Y / Z) in the fiducial frame's axes -> images (n, 2), mm from FC."""
        q = self.principal_distance_mm * directions
        x2 = (q * q).sum(axis=1) / self.rho_scale_mm**2
        factor = np.zeros_like(x2)
        for k in reversed(self.radial):
            factor = (factor + k) * x2
        return np.asarray(self.symmetry_mm) + q * (1.0 + factor)[:, None]


@dataclass(frozen=True)
class Fit:
    """One target model fitted to the certified one."""

    format: str
    model: str  # the target's name for it (OPENCV, FULL_OPENCV, frame)
    width: int
    height: int
    parameters: dict
    rms_px: float
    max_px: float
    text: str  # the file


def image_size_px(lens: CertifiedLens, pixel_mm: float) -> tuple[int, int]:
    return round(lens.width_mm / pixel_mm), round(lens.height_mm / pixel_mm)


def sample_directions(lens: CertifiedLens, points: int = GRID_POINTS) -> np.ndarray:
    """Ideal directions whose ideal images fill the format on a square grid: (n, 2), fiducial axes."""
    xs = np.linspace(-lens.width_mm / 2, lens.width_mm / 2, points)
    ys = np.linspace(-lens.height_mm / 2, lens.height_mm / 2, points)
    grid = np.array([(x, y) for y in ys for x in xs])
    return (grid - np.asarray(lens.symmetry_mm)) / lens.principal_distance_mm


def certified_pixels(lens: CertifiedLens, directions: np.ndarray, pixel_mm: float, *, origin: float) -> np.ndarray:
    """The certified model's images in pixels (u right, v down); ``origin`` is the pixel coordinate of the
    image's left and top edge (-0.5 for OpenCV, 0 for COLMAP and Metashape)."""
    width, height = image_size_px(lens, pixel_mm)
    image = lens.image_mm(directions)
    return np.column_stack([origin + width / 2 + image[:, 0] / pixel_mm, origin + height / 2 - image[:, 1] / pixel_mm])


def to_camera(directions: np.ndarray) -> np.ndarray:
    """Fiducial axes (y up) -> the software's camera frame (x right, y down, z forward): (X / Z, Y / Z)."""
    return np.column_stack([directions[:, 0], -directions[:, 1]])


def brown(xy: np.ndarray, radial, p_first: float, p_second: float) -> np.ndarray:
    """OpenCV's distortion of normalised points: radial (k1, k2, k3, ...) and tangential (p1, p2)."""
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    factor = np.zeros_like(r2)
    for k in reversed(tuple(radial)):
        factor = (factor + k) * r2
    return np.column_stack([x * (1 + factor) + 2 * p_first * x * y + p_second * (r2 + 2 * x * x),
                            y * (1 + factor) + p_first * (r2 + 2 * y * y) + 2 * p_second * x * y])


@dataclass(frozen=True)
class Setup:
    """What every format's fit starts from: the certified lens, the pixel size, the image and the grid of
    directions in the camera's axes."""

    lens: CertifiedLens
    pixel_mm: float
    width: int
    height: int
    directions: np.ndarray
    camera: np.ndarray
    f_px: float
    source: str


@dataclass(frozen=True)
class Format:
    """A camera-model file: one registration (``register``) gives its name (the API's and the page's choice),
    how a person names it, the file it downloads as, its media type, and the fit that writes it. The API's
    schema, the download, the page's choices and the README read it from ``FORMATS``."""

    name: str
    label: str
    file_name: str
    media_type: str
    description: str
    fit: Callable[[Setup], Fit]


FORMATS: dict[str, Format] = {}


def register(format_: Format) -> Format:
    FORMATS[format_.name] = format_
    return format_


def fit_camera_model(lens: CertifiedLens, target: str, pixel_mm: float, *, source: str = "") -> Fit:
    """Fit ``target`` (a name of ``FORMATS``) to the certified model at ``pixel_mm``.

    Raises
    ------
    ValueError
        An unknown format, or a pixel size that is not a number between MIN_PIXEL_MM and MAX_PIXEL_MM.
    """
    if target not in FORMATS:
        raise ValueError(f"unknown format {target!r}; expected one of {', '.join(FORMATS)}")
    if not (isinstance(pixel_mm, (int, float)) and math.isfinite(pixel_mm)
            and MIN_PIXEL_MM <= pixel_mm <= MAX_PIXEL_MM):
        raise ValueError(f"pixel_mm must be a pixel size in mm from {MIN_PIXEL_MM:g} to {MAX_PIXEL_MM:g} "
                         f"(e.g. 0.012 for 12 um); got {pixel_mm!r}")
    width, height = image_size_px(lens, pixel_mm)
    directions = sample_directions(lens)
    return FORMATS[target].fit(Setup(lens, pixel_mm, width, height, directions, to_camera(directions),
                                     lens.principal_distance_mm / pixel_mm, source))


def _fit_metashape(s: Setup) -> Fit:
    """Metashape's frame camera: f, cx, cy (from the image centre), k1..k4, p1, p2."""
    truth = certified_pixels(s.lens, s.directions, s.pixel_mm, origin=0.0)

    def project(theta):
        f, cx, cy, *k, p1, p2 = theta
        # Metashape's P1 is OpenCV's p2 and its P2 OpenCV's p1 (its x' carries P1 (r^2 + 2 x^2))
        distorted = brown(s.camera, k, p2, p1)
        return np.column_stack([s.width / 2 + cx + f * distorted[:, 0], s.height / 2 + cy + f * distorted[:, 1]])

    names = ("f", "cx", "cy", "k1", "k2", "k3", "k4", "p1", "p2")
    start = [s.f_px, s.lens.symmetry_mm[0] / s.pixel_mm, -s.lens.symmetry_mm[1] / s.pixel_mm, 0, 0, 0, 0, 0, 0]
    theta, rms, worst = _fit(project, start, truth)
    parameters = dict(zip(names, theta))
    return Fit("metashape", "frame", s.width, s.height, parameters, rms, worst,
               _metashape_text(parameters, s.width, s.height, rms, worst, s.pixel_mm, s.lens, s.source))


def _fit_brown(s: Setup, origin: float, terms: int):
    """OpenCV's model with fx = fy and ``terms`` radial terms, pixels from ``origin``: (parameters, RMS, max)."""
    truth = certified_pixels(s.lens, s.directions, s.pixel_mm, origin=origin)

    def project(theta):  # fx = fy, cx, cy, k1, k2, p1, p2, (k3)
        f, cx, cy, k1, k2, p1, p2, *k3 = theta
        distorted = brown(s.camera, (k1, k2, *k3), p1, p2)
        return np.column_stack([f * distorted[:, 0] + cx, f * distorted[:, 1] + cy])

    centre = (origin + s.width / 2 + s.lens.symmetry_mm[0] / s.pixel_mm,
              origin + s.height / 2 - s.lens.symmetry_mm[1] / s.pixel_mm)
    theta, rms, worst = _fit(project, [s.f_px, *centre, 0, 0, 0, 0] + [0] * (terms - 2), truth)
    return dict(zip(("f", "cx", "cy", "k1", "k2", "p1", "p2", "k3"), theta)), rms, worst


def _fit_opencv(s: Setup) -> Fit:
    """OpenCV: the first pixel's centre at (0, 0), three radial terms."""
    parameters, rms, worst = _fit_brown(s, -0.5, 3)
    return Fit("opencv", "opencv", s.width, s.height, parameters, rms, worst,
               _opencv_text(parameters, s.width, s.height, rms, worst, s.pixel_mm, s.lens, s.source))


def _fit_colmap(s: Setup) -> Fit:
    """COLMAP: the first pixel's centre at (0.5, 0.5); OPENCV (two radial terms) when they fit within
    COLMAP_OPENCV_MAX_PX, else FULL_OPENCV."""
    model = "OPENCV"
    parameters, rms, worst = _fit_brown(s, 0.0, 2)
    if worst > COLMAP_OPENCV_MAX_PX:
        model = "FULL_OPENCV"
        parameters, rms, worst = _fit_brown(s, 0.0, 3)
    return Fit("colmap", model, s.width, s.height, parameters, rms, worst,
               _colmap_text(model, parameters, s.width, s.height, rms, worst, s.pixel_mm, s.lens, s.source))


register(Format("opencv", "OpenCV (YAML)", "opencv.yml", "text/plain", "OpenCV FileStorage YAML", _fit_opencv))
register(Format("colmap", "COLMAP (cameras.txt)", "cameras.txt", "text/plain", "COLMAP cameras.txt", _fit_colmap))
register(Format("metashape", "Agisoft Metashape (XML)", "metashape.xml", "application/xml",
                "Metashape's calibration XML", _fit_metashape))


def _fit(project, start, truth):
    """Least squares of the target's pixels against the certified ones: (parameters, RMS, max) in pixels."""
    start = np.asarray(start, dtype=float)
    scale = np.where(np.abs(start) > 0, np.abs(start), 1.0)

    def residuals(scaled):
        return (project(scaled * scale) - truth).ravel()

    solution = optimize.least_squares(residuals, np.where(start != 0, 1.0, 0.0), method="lm", xtol=1e-15,
                                      ftol=1e-15, gtol=1e-15, max_nfev=2000)
    theta = solution.x * scale
    distance = np.hypot(*(project(theta) - truth).T)
    return [float(v) for v in theta], float(np.sqrt(np.mean(distance**2))), float(distance.max())


def _comments(lens: CertifiedLens, pixel_mm: float, rms: float, worst: float, source: str, prefix: str) -> list[str]:
    lines = [
        f"Camera model from {source or 'a calibration certificate'}, fitted to the certified model",
        f"(principal distance {lens.principal_distance_mm:.4f} mm, radial distortion about the point of symmetry at "
        f"x {lens.symmetry_mm[0]:+.4f} mm, y {lens.symmetry_mm[1]:+.4f} mm in the fiducial frame).",
        f"Image: {lens.width_mm:g} x {lens.height_mm:g} mm at {pixel_mm:g} mm pixels, centred on the fiducial "
        "centre; columns along +x (toward A), rows along -y: fiducial y is up, image rows go down.",
        f"Fit over {GRID_POINTS} x {GRID_POINTS} directions filling the format: RMS {rms:.2e} px, largest "
        f"{worst:.2e} px.",
        f"The calibrator measured the lens to {lens.max_angle_deg:g} degrees off axis; beyond that (the corners) "
        "the polynomial is extrapolated.",
        "Principal point = point of symmetry; the PPA differs by a rotation of the camera (exterior orientation).",
    ]
    return [f"{prefix}{line}" for line in lines]


def _opencv_text(p, width, height, rms, worst, pixel_mm, lens, source) -> str:
    comments = "\n".join(_comments(lens, pixel_mm, rms, worst, source, "# "))
    return (f"%YAML:1.0\n---\n{comments}\n# OpenCV pixel convention: the centre of the first pixel is (0, 0).\n"
            f"image_width: {width}\nimage_height: {height}\n"
            "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
            f"   data: [ {p['f']!r}, 0., {p['cx']!r}, 0., {p['f']!r}, {p['cy']!r}, 0., 0., 1. ]\n"
            "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n"
            f"   data: [ {p['k1']!r}, {p['k2']!r}, {p['p1']!r}, {p['p2']!r}, {p['k3']!r} ]\n"
            f"fit_rms_px: {rms!r}\nfit_max_px: {worst!r}\n")


def _colmap_text(model, p, width, height, rms, worst, pixel_mm, lens, source) -> str:
    comments = "\n".join(_comments(lens, pixel_mm, rms, worst, source, "# "))
    values = [p["f"], p["f"], p["cx"], p["cy"], p["k1"], p["k2"], p["p1"], p["p2"]]
    if model == "FULL_OPENCV":
        values += [p["k3"], 0.0, 0.0, 0.0]
    return ("# Camera list with one line of data per camera:\n#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
            f"# Number of cameras: 1\n{comments}\n# COLMAP pixel convention: the centre of the first pixel is "
            f"(0.5, 0.5). Model {model}: fx, fy, cx, cy, k1, k2, p1, p2"
            f"{', k3, k4, k5, k6' if model == 'FULL_OPENCV' else ''}.\n"
            f"1 {model} {width} {height} {' '.join(repr(float(v)) for v in values)}\n")


def _metashape_text(p, width, height, rms, worst, pixel_mm, lens, source) -> str:
    comments = "\n".join(f"<!-- {line} -->" for line in _comments(lens, pixel_mm, rms, worst, source, ""))
    fields = "".join(f"  <{name}>{p[name]!r}</{name}>\n"
                     for name in ("f", "cx", "cy", "k1", "k2", "k3", "k4", "p1", "p2"))
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            f"{comments}\n<!-- Metashape frame camera: cx, cy from the image centre (pixels); p1, p2 in Metashape's "
            "order (its p1 is OpenCV's p2). -->\n"
            f"<calibration>\n  <projection>frame</projection>\n  <width>{width}</width>\n  <height>{height}</height>\n"
            f"{fields}</calibration>\n")
