"""The figures: every text at least MIN_TEXT_PT, and Figure 3's labels clear of each other and of every
line, on plates from the forward model with known tipping (random tilt, azimuth, orientation, focal length)."""

import datetime
import math
import re

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg

from calibration import plots
from calibration.reduction import reduce_plate
from calibration.selectors import CflPoint
from tests.reduction.forward_model import TippedCamera, expose


def random_plate(rng, seed_calibrator) -> dict:
    f = rng.uniform(85.0, 310.0)
    camera = TippedCamera(f, epsilon_deg=rng.uniform(0.005, 0.5), tip_azimuth_deg=rng.uniform(0.0, 360.0))
    orientation = float(rng.choice([0.0, 90.0, 180.0, 270.0, rng.uniform(0.0, 360.0)]))
    return reduce_plate(seed_calibrator, expose(camera, seed_calibrator, orientation),
                        orientation_deg=orientation).to_dict()


def boxes(figure):
    """Each non-empty text of the figure's axes with its extent (its circle, for the marks A to D)."""
    renderer = FigureCanvasAgg(figure).get_renderer()
    figure.draw_without_rendering()
    return [(text.get_text(), (text.get_bbox_patch() or text).get_window_extent(renderer))
            for text in figure.axes[0].texts if text.get_text()]


def segments(axes):
    """The axes' guide lines (two-point lines) and its arrows, in display coordinates."""
    guides = [axes.transData.transform(line.get_xydata()) for line in axes.lines if len(line.get_xydata()) == 2]
    arrows = [axes.transData.transform(np.array([text.xyann, text.xy])) for text in axes.texts if not text.get_text()]
    return guides, arrows


def meets(box, segment) -> bool:
    """Whether the segment passes through the box: sampled every tenth of a pixel."""
    (x0, y0), (x1, y1) = segment
    steps = max(2, int(math.hypot(x1 - x0, y1 - y0) * 10))
    t = np.linspace(0, 1, steps)
    x, y = x0 + t * (x1 - x0), y0 + t * (y1 - y0)
    return bool(np.any((x > box.x0) & (x < box.x1) & (y > box.y0) & (y < box.y1)))


def test_figure_3_labels_meet_no_other_label_and_no_arrow(seed_calibrator):
    rng = np.random.default_rng(20261215)
    labels = over_guides = 0
    for case in range(40):
        figure = plots.figure3(random_plate(rng, seed_calibrator))
        found = boxes(figure)
        assert len(found) == 4 + 4 + 2 + 4  # the marks, the banks, the diameters' c, d and its parts
        guides, arrows = segments(figure.axes[0])
        inside = figure.bbox
        for i, (text, box) in enumerate(found):
            assert inside.x0 <= box.x0 and box.x1 <= inside.x1 and inside.y0 <= box.y0 and box.y1 <= inside.y1, \
                (case, text)
            for other, other_box in found[i + 1:]:
                assert not box.overlaps(other_box), (case, text, other)
            if text not in "ABCD":  # the marks sit at the ends of their axes, on purpose
                assert not any(meets(box, arrow) for arrow in arrows), (case, text)
                labels += 1
                over_guides += any(meets(box, guide) for guide in guides)
    # a guide line under a label's white halo is the exception
    assert over_guides <= 0.05 * labels, (over_guides, labels)


def font_sizes(svg: str) -> list[float]:
    return [float(size) for size in re.findall(r"font-size: ([\d.]+)px", svg)]


def test_every_figure_text_is_at_least_the_minimum(seed_calibrator, db):  # db: the figures cache
    rng = np.random.default_rng(7)
    result = random_plate(rng, seed_calibrator)
    fiducials = {"marks": [{"name": n, "x_mm": x, "y_mm": y} for n, x, y in (
        ("A", 113, 0), ("B", -113, 0), ("C", 0, 113), ("D", 0, -113), ("1", -110, -110), ("2", 110, 110))],
        "ppa_mm": {"x": {"value": 0.004, "standard_uncertainty": 0.001},
                   "y": {"value": -0.003, "standard_uncertainty": 0.001}},
        "point_of_symmetry_mm": {"x": {"value": 0.004, "standard_uncertainty": 0.005},
                                 "y": {"value": -0.003, "standard_uncertainty": 0.005}}}
    trend = [CflPoint(date=datetime.date(2025, 11, 2), cfl_mm=153.288, expanded_mm=0.007, issued=True),
             CflPoint(date=datetime.date(2026, 12, 3), cfl_mm=153.291, expanded_mm=0.007, issued=False)]
    from calibration.reduction import adjust_calibration
    from tests.reduction.forward_model import CalibrationSetup, polynomial_lens

    camera = CalibrationSetup(153.0, polynomial_lens(4e-4, -3e-4), tip_deg=0.25, deviation_deg=0.005)
    semi = adjust_calibration(seed_calibrator, [(w, camera.expose(seed_calibrator, w)) for w in (0.0, 180.0)],
                              asymmetry="never").to_dict()["distortion_semi_diagonals"]
    semi_svg = plots.semi_diagonal_svg(semi)
    # one curve per semi-diagonal and the mean, each named in the legend
    assert all(f"{entry['azimuth_deg']:g}°" in semi_svg for entry in semi if entry["azimuth_deg"] is not None)
    assert "mean" in semi_svg and len(semi) == 5
    figures = {"figure 3": plots.figure3_svg(result), "trend": plots.cfl_trend_svg(trend), "semi-diagonals": semi_svg,
               **{f"figure 5 {i}": plots.figure5_svg(d) for i, d in enumerate(result["diameters"])},
               **{f"fiducial {i}": svg for i, svg in enumerate(plots.fiducial_svg(fiducials))}}
    for name, svg in figures.items():
        sizes = font_sizes(svg)
        assert len(sizes) >= 5, name
        assert min(sizes) >= plots.MIN_TEXT_PT, (name, min(sizes))
    # the page's and the print's figures are one drawing: only the font's name differs
    page, paper = plots.plate_figures(result), plots.plate_figures(result, print_=True)
    assert "Cert Sans" in paper["figure3"] and "DejaVu Sans" not in paper["figure3"]
    assert paper["figure3"].replace("Cert Sans", "DejaVu Sans") == page["figure3"]



def test_figure_5_draws_each_curves_markers_as_one_path_at_its_points(seed_calibrator):
    """The markers of a curve are one path (no ``<use>`` per point), each subpath a marker at its point."""
    rng = np.random.default_rng(5)
    diameter = random_plate(rng, seed_calibrator)["diameters"][0]
    svg = plots.figure5_svg(diameter)
    assert "<use" not in svg
    first = diameter["banks"][0]
    rows = sorted(diameter["table8"], key=lambda row: plots._signed_beta(row, first))
    # curve 1's open circles: white fill, one closed subpath per row, each circle of radius 2.5 about its point
    circles = re.search(r'<path d="([^"]+)" style="fill: #ffffff; stroke: #1d2733; stroke: #1d2733"/>', svg)
    assert circles, "curve 1's markers"
    subpaths = [[float(v) for v in re.findall(r"[-\d.e]+", part)] for part in circles.group(1).split("M")[1:]]
    assert len(subpaths) == len(rows)
    extents = [(min(p[0::2]), max(p[0::2]), min(p[1::2]), max(p[1::2])) for p in subpaths]
    xs = [(left + right) / 2 for left, right, _, _ in extents]
    assert xs == sorted(xs) and len(set(xs)) == len(xs)  # left to right in beta, as the data, one per point
    for left, right, bottom, top in extents:  # each a circle of radius 2.5 (markersize 5)
        assert abs(right - left - 5.0) < 1e-4
        assert abs(top - bottom - 5.0) < 1e-4
