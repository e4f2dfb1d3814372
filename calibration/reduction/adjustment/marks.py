"""The fiducial frame's figures: the marks, their distances, the PPA and the point of symmetry."""

import math

import numpy as np

from ..fiducials import CENTRAL, COLLIMATION_MARKS, CORNER_MARKS, fiducial_frame, mark_distances
from .model import COMPLEX_STEP
from .quantities import Quantity

# Central differences on the comparator coordinates of the marks (mm): smooth functions of them.
_MARK_STEP_MM = 1e-5
FIDUCIAL_FRAME = "origin FC (where lines A-B and C-D cross), +x along B->A, +y perpendicular toward C"


def _plate_fiducials(coordinates: dict, central_model_mm=None) -> dict:
    """One plate's figures from its marks' comparator coordinates {name: (..., 2)}: the angle between the
    lines, the marks in the fiducial frame, their distances and, with a central image and the model's
    central image relative to the point of symmetry, the point of symmetry there. A batch of coordinates
    (perturbed copies) gives a batch of figures."""
    frame = fiducial_frame(coordinates)
    figures = {"angle": np.asarray(frame.angle_between_lines_deg)[..., None], "centre": frame.centre}
    marks = {name: frame.to_frame(point) for name, point in coordinates.items() if name != CENTRAL}
    figures |= marks
    pairs = mark_distances({name: point.reshape(-1, 2)[0] for name, point in marks.items()})
    for a, b, _ in pairs:
        figures[("distance", a, b)] = np.hypot(*np.moveaxis(marks[a] - marks[b], -1, 0))[..., None]
    if CENTRAL in coordinates and central_model_mm is not None:
        figures["symmetry"] = frame.to_frame(coordinates[CENTRAL]) - central_model_mm
    return figures


def _perturbed(coordinates: dict) -> tuple[dict, list[str]]:
    """The plate's coordinates as one batch: row 0 as measured, then each mark's x and y moved by +- a
    step (rows 1 + 4k .. 4 + 4k), then every coordinate scaled by 1 + 1e-6 and 1 - 1e-6 (the last two)."""
    marks = [name for name in coordinates if name != CENTRAL]
    rows = 1 + 4 * len(marks) + 2
    batch = {name: np.tile(np.asarray(point, dtype=float), (rows, 1)) for name, point in coordinates.items()}
    for k, name in enumerate(marks):
        for axis in range(2):
            batch[name][1 + 4 * k + 2 * axis, axis] += _MARK_STEP_MM
            batch[name][2 + 4 * k + 2 * axis, axis] -= _MARK_STEP_MM
    for name in batch:
        batch[name][-2] *= 1 + 1e-6
        batch[name][-1] *= 1 - 1e-6
    return batch, marks


class _PlateMarks:
    """The figures of the plates' fiducial files and what the marks' pointing and the comparator's scale
    do to them: per plate its figures, their mark-pointing variance (central differences on each mark
    coordinate, u_fiducial_mm each, independent; the central image's own pointing error is the adjustment's,
    not a mark's) and their change per ppm of scale (every comparator coordinate scaled, the central image's
    too). Every figure of the calibration is the mean of the plates that have it."""

    def __init__(self, files, central_models, *, u_fiducial_mm, scale_ppm, temperature_ppm, r_factor=1.0):
        self.scale_ppm, self.temperature_ppm = scale_ppm, temperature_ppm
        self.plates = []
        for item, central in zip(files, central_models):
            # the marks were read on the comparator of the r: the same correction to 20 degC
            coordinates = {name: point * r_factor for name, point in item.coordinates().items()}
            batch, marks = _perturbed(coordinates)
            computed = _plate_fiducials(batch, central)
            figures = {key: value[0] for key, value in computed.items()}
            variance = {}
            for key, value in computed.items():
                plus, minus = value[1:1 + 4 * len(marks):2], value[2:2 + 4 * len(marks):2]
                variance[key] = (((plus - minus) / (2 * _MARK_STEP_MM) * u_fiducial_mm) ** 2).sum(axis=0)
            per_ppm = {key: (value[-2] - value[-1]) / 2 for key, value in computed.items()}
            self.plates.append((figures, variance, per_ppm))

    def mean_of(self, key):
        """The figure's mean over the plates that have it, its mark-pointing variance and its change per ppm."""
        having = [(figures[key], variance[key], per_ppm[key]) for figures, variance, per_ppm in self.plates
                  if key in figures]
        n = len(having)
        return sum(v for v, _, _ in having) / n, sum(m for _, m, _ in having) / n**2, sum(p for _, _, p in having) / n

    def quantities(self, key) -> list[Quantity]:
        """A figure of the marks alone: pointing, scale and temperature; infinite degrees of freedom."""
        value, mark_variance, ppm = self.mean_of(key)
        common = (ppm * self.scale_ppm) ** 2 + (ppm * self.temperature_ppm) ** 2
        return [Quantity(float(v), float(math.sqrt(max(m + c, 0.0)))) for v, m, c in zip(value, mark_variance, common)]

    def keys(self):
        return {key for figures, _, _ in self.plates for key in figures}

    def frame_figures(self) -> dict:
        """The angle between the lines, the marks in the frame and their distances, each with its uncertainty."""
        keys = self.keys()
        order = COLLIMATION_MARKS + CORNER_MARKS
        names = sorted((key for key in keys if isinstance(key, str) and key in order), key=order.index)
        distances = sorted((key for key in keys if isinstance(key, tuple)),
                           key=lambda key: (order.index(key[1]) > 3, order.index(key[1]), order.index(key[2])))
        marks = {name: self.quantities(name) for name in names}
        return {
            "angle_between_lines_deg": self.quantities("angle")[0].to_dict(),
            "marks": [{"name": name, "x_mm": x_q.value, "y_mm": y_q.value, "x": x_q.to_dict(), "y": y_q.to_dict()}
                      for name, (x_q, y_q) in marks.items()],
            "distances": [{"from": a, "to": b, "mm": q.value, "quantity": q.to_dict()}
                          for (_, a, b), q in ((key, self.quantities(key)[0]) for key in distances)],
        }


def fiducial_marks(files, *, u_fiducial_mm: float = 0.001, scale_ppm: float = 0.0) -> dict:
    """The fiducial frame's figures of plates' fiducial files alone (no adjustment): the angle between the
    lines, every mark in the frame and the distances between marks, each the mean of the plates with its
    uncertainty (mark pointing u_fiducial_mm per coordinate, the comparator's scale)."""
    return _PlateMarks(files, [None] * len(files), u_fiducial_mm=u_fiducial_mm, scale_ppm=scale_ppm,
                       temperature_ppm=0.0).frame_figures()


def fiducial_document(model, x, gain, propagation, fiducials, *, u_fiducial_mm) -> dict:
    """The "fiducials" of the document: the plates' fiducial frames, the marks, their distances, the
    point of symmetry and (with two orientations) the PPA in them, each with its uncertainty. Every figure
    is a mean over the plates that have it. The positions' variance: the adjustment's share (its parameters'
    covariance, through the model's central image and PPA, grown by the Birge ratio like every figure),
    the comparator's scale and temperature (on r and on the marks together), the decentring bound (the
    point of symmetry), and the pointing of the marks."""
    central, d_central, ppa_rel, d_ppa = _central_and_ppa(model, x)
    used = [j for j, item in enumerate(fiducials) if item is not None]
    plates = _PlateMarks([fiducials[j] for j in used], [central[j] for j in used], u_fiducial_mm=u_fiducial_mm,
                         scale_ppm=propagation.scale_ppm, temperature_ppm=propagation.temperature_ppm,
                         r_factor=model.r_factor)
    with_central = [j for j, (figures, _, _) in zip(used, plates.plates) if "symmetry" in figures]
    ppa = symmetry = None
    if with_central:
        d_mean = -np.mean(d_central[:, with_central], axis=1)  # (parameters, 2)
        # the PPA in the fiducial frame is where the untipped camera's axis meets the plate: the decentring,
        # which moves the point of symmetry against the deviation P, leaves it where it is
        if model.separable:
            ppa = _position(plates, propagation, ppa_rel, d_mean + d_ppa, gain, ())
        symmetry = _position(plates, propagation, np.zeros(2), d_mean + np.zeros_like(d_ppa), gain, (0, 1))
    return {
        "frame": FIDUCIAL_FRAME,
        "u_fiducial_mm": u_fiducial_mm,
        "plates_used": len(used),
        **plates.frame_figures(),
        "ppa_mm": ppa,
        "ppa_determined": model.separable,
        "ppa_statement": None if model.separable else (
            "not determined: with one orientation the camera's deviation is not told from the set-up's tip; "
            "the point of symmetry is given in the fiducial frame"),
        # kept for documents before 2.0: the PPA stated apart from the point of symmetry
        "ppa_separate_from_symmetry": model.separable,
        "point_of_symmetry_mm": symmetry,
        "plates": [{
            "orientation_deg": model.orientations_deg[j],
            "centre_mm": [float(v) for v in figures["centre"]],
            "angle_between_lines_deg": float(figures["angle"][0]),
            "ppa_mm": dict(zip("xy", (float(v) for v in figures["symmetry"] + ppa_rel)))
            if "symmetry" in figures and model.separable else None,
        } for j, (figures, _, _) in zip(used, plates.plates)],
    }


def _central_and_ppa(model, x):
    """Each plate's central image relative to the point of symmetry (plates, 2), the PPA relative to it (2),
    and their derivatives by the parameters, by complex steps: (parameters, plates, 2) and (parameters, 2)."""
    X = np.tile(x.astype(complex), (model.size, 1))
    X[np.arange(model.size), np.arange(model.size)] += 1j * COMPLEX_STEP
    central = model.central_images(x[None, :])[0]
    d_central = model.central_images(X).imag / COMPLEX_STEP
    ppa_rel = model.ppa(x[None, :])[0]
    d_ppa = model.ppa(X).imag / COMPLEX_STEP
    return central, d_central, ppa_rel, d_ppa


def _position(plates, propagation, offset, d_position, gain, symmetry_rows) -> dict:
    """Mean over the plates of (central image in the frame - model central image) + offset, its derivative by
    the parameters ``d_position`` (parameters, 2), with its uncertainty and region."""
    symmetry, mark_variance, ppm = plates.mean_of("symmetry")
    quantities, covariance, adjustment, _ = propagation.quantities(
        symmetry + offset, d_position.T @ gain, scale_extra=ppm * propagation.scale_ppm,
        temperature_extra=ppm * propagation.temperature_ppm, symmetry_rows=symmetry_rows)
    covariance = covariance + np.diag(mark_variance)
    quantities = [Quantity(q.value, float(math.sqrt(covariance[i, i])),
                           propagation.effective_dof(covariance[i, i], adjustment[i, i]))
                  for i, q in enumerate(quantities)]
    return {**{axis: q.to_dict() for axis, q in zip("xy", quantities)},
            "region_95": propagation.region(covariance, adjustment, [0, 1])}
