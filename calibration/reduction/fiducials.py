"""The fiducial frame of a plate and the camera's points in it (USGS-style reports).

A fiducial file holds the comparator coordinates (mm) of the fiducial marks and
of the central image of one plate: the collimation marks A, B, C and D
(+x toward A, +y toward C), optionally the corner marks 1 to 8 and the central
image, as the comparator was pointed at it for the r-tables.

- The **fiducial centre** FC is the intersection of lines A-B and C-D:
  ``A + s (B - A) = C + u (D - C)``.
- The **fiducial frame**: origin FC, +x along B -> A, +y perpendicular to it
  toward C. The frame is built from the marks alone, so a plate read emulsion
  up or down, turned or shifted on the comparator, gives the same coordinates.
- The **angle between the lines** is the angle from B -> A to D -> C (a camera
  specification: 90 degrees within a minute or so).
"""

import math
from dataclasses import dataclass

import numpy as np

from .errors import FiducialError

COLLIMATION_MARKS = ("A", "B", "C", "D")
CORNER_MARKS = tuple(str(i) for i in range(1, 9))
CENTRAL = "central"
POINT_NAMES = COLLIMATION_MARKS + CORNER_MARKS + (CENTRAL,)
HEADER = ("point", "x_mm", "y_mm")
# Lines A-B and C-D that cross this far from a right angle are marks named in the wrong
# order or a typing error; cameras are made to 90 degrees within a minute of arc.
MAX_LINE_DEPARTURE_DEG = 5.0
# The central image of any mapping camera falls within a millimetre or two of the
# fiducial centre; further off it is another point.
MAX_CENTRAL_OFFSET_MM = 5.0
# A comparator's stage is well under a metre; an aerial camera's marks lie 20 to 300 mm apart (a 230 mm format
# has them about 226 mm apart). Coordinates beyond the range, or marks too close to make a frame, are typos.
MAX_COORDINATE_MM = 1000.0
MIN_MARK_SEPARATION_MM = 10.0


@dataclass(frozen=True)
class FiducialFile:
    """The comparator coordinates of one plate's marks (and central image), as read."""

    source: str
    points: tuple[tuple[str, float, float, int], ...]  # (name, x mm, y mm, line), in the file's order
    header_line: int = 1

    def coordinates(self) -> dict[str, np.ndarray]:
        return {name: np.array([x, y]) for name, x, y, _ in self.points}


@dataclass(frozen=True)
class FiducialFrame:
    """FC and the frame's axes in comparator coordinates, and the angle between the lines."""

    centre: np.ndarray
    x_axis: np.ndarray
    y_axis: np.ndarray
    angle_between_lines_deg: float

    def to_frame(self, point) -> np.ndarray:
        """A comparator point (..., 2) in the fiducial frame (a batch of frames takes a batch of points)."""
        offset = np.asarray(point) - self.centre
        return np.stack([(offset * self.x_axis).sum(axis=-1), (offset * self.y_axis).sum(axis=-1)], axis=-1)


def _dot(u, v):
    return (u * v).sum(axis=-1)


def fiducial_frame(points: dict) -> FiducialFrame:
    """The fiducial frame of marks given as {name: (x, y)} in comparator coordinates (A to D needed).
    Each point may be a batch (..., 2): one frame per row, for perturbed copies of the marks."""
    a, b, c, d = (np.asarray(points[name], dtype=float) for name in COLLIMATION_MARKS)
    along_ab, along_cd = b - a, d - c
    # A + s (B - A) = C + u (D - C): two equations in s and u, by Cramer's rule
    determinant = -along_ab[..., 0] * along_cd[..., 1] + along_ab[..., 1] * along_cd[..., 0]
    rhs = c - a
    s = (-rhs[..., 0] * along_cd[..., 1] + rhs[..., 1] * along_cd[..., 0]) / determinant
    centre = a + s[..., None] * along_ab
    x_axis = (a - b) / np.sqrt(_dot(a - b, a - b))[..., None]
    toward_c = (c - centre) - _dot(c - centre, x_axis)[..., None] * x_axis
    y_axis = toward_c / np.sqrt(_dot(toward_c, toward_c))[..., None]
    d_to_c = c - d
    angle = np.arctan2(_dot(d_to_c, y_axis), _dot(d_to_c, x_axis))
    return FiducialFrame(centre=centre, x_axis=x_axis, y_axis=y_axis,
                         angle_between_lines_deg=np.degrees(angle))


def check_marks(fiducials: FiducialFile) -> FiducialFrame:
    """The plate's frame, or a FiducialError naming the file, line and reason."""
    points = fiducials.coordinates()
    lines = {name: line for name, _, _, line in fiducials.points}
    missing = [name for name in COLLIMATION_MARKS if name not in points]
    if missing:
        raise FiducialError(fiducials.source, fiducials.header_line,
                            f"missing the collimation mark{'s' if len(missing) > 1 else ''} {', '.join(missing)}: "
                            "the fiducial centre is where lines A-B and C-D cross")
    for name, x, y, line in fiducials.points:
        if not (abs(x) <= MAX_COORDINATE_MM and abs(y) <= MAX_COORDINATE_MM):
            raise FiducialError(fiducials.source, line,
                                f"point {name} at ({x:g}, {y:g}) mm lies beyond ±{MAX_COORDINATE_MM:g} mm: no "
                                "comparator measures there (a typo, or another unit?)")
    for first, second in (("A", "B"), ("C", "D")):
        if np.allclose(points[first], points[second], rtol=0, atol=1e-9):
            raise FiducialError(fiducials.source, lines[second],
                                f"marks {first} and {second} are at the same point; they make no line")
        apart = float(np.hypot(*np.subtract(points[first], points[second])))
        if apart < MIN_MARK_SEPARATION_MM:
            raise FiducialError(fiducials.source, lines[second],
                                f"marks {first} and {second} are {apart:.4g} mm apart, less than "
                                f"{MIN_MARK_SEPARATION_MM:g} mm: no camera's marks are (a typo, or another unit?)")
    with np.errstate(divide="ignore", invalid="ignore"):
        frame = fiducial_frame(points)
    angle = float(frame.angle_between_lines_deg)
    if not math.isfinite(angle) or abs(angle - 90.0) > MAX_LINE_DEPARTURE_DEG:
        shown = "are parallel" if not math.isfinite(angle) else f"cross at {angle:.2f} degrees"
        raise FiducialError(fiducials.source, lines["D"],
                            f"lines A-B and C-D {shown}, not about 90: are the marks named as on the camera "
                            "(+x toward A, +y toward C, A opposite B)?")
    if CENTRAL in points:
        offset = float(np.hypot(*frame.to_frame(points[CENTRAL])))
        if offset > MAX_CENTRAL_OFFSET_MM:
            raise FiducialError(fiducials.source, lines[CENTRAL],
                                f"the central image is {offset:.1f} mm from the fiducial centre, more than "
                                f"{MAX_CENTRAL_OFFSET_MM:g} mm: is it the central image?")
    return frame


def mark_distances(marks: dict) -> list[tuple[str, str, float]]:
    """Distances (mm) A-B, C-D, and between the corner marks present: each to the next around the
    format (by direction from FC), and each to the one opposite (the diagonals)."""
    pairs = [("A", "B"), ("C", "D")]
    corners = sorted((name for name in CORNER_MARKS if name in marks),
                     key=lambda name: math.atan2(marks[name][1], marks[name][0]))
    if len(corners) >= 2:
        pairs += list(zip(corners, corners[1:] + corners[:1])) if len(corners) > 2 else [tuple(corners)]
    if len(corners) >= 4 and len(corners) % 2 == 0:
        half = len(corners) // 2
        pairs += [(corners[i], corners[i + half]) for i in range(half)]
    return [(a, b, float(np.hypot(*(marks[a] - marks[b])))) for a, b in pairs]
