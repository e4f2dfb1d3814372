"""The figures of the NBS paper, drawn from a stored result document.

Figure 5 (per diameter) and Figure 3 (per plate) are matplotlib ``Figure``
objects (never pyplot in a server) rendered to inline SVG, with text kept as
text so that pages and certificates can search and scale it.

One style serves the pages and the certificate: the figures are small (about
4 inches) and their text at least ``MIN_TEXT_PT``, so that as drawn 550 px wide
on a page, 330 px on a phone, or 100 mm on paper, no text of a figure is
smaller than the text around it. For print only the font's name changes (the
certificate embeds its own copy of DejaVu Sans).
"""

import hashlib
import io
import json
import math
import re

from django.core.cache import caches
from matplotlib import rc_context
from matplotlib.backends.backend_svg import FigureCanvasSVG
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from common.drawing import DRAWING

_STYLE = {
    "svg.fonttype": "none",
    "font.family": "DejaVu Sans",
    "font.size": 9.5,
    "axes.titlesize": 9.5,
    "axes.labelsize": 9.5,
    "xtick.labelsize": 9,
    "ytick.labelsize": 9,
    "legend.fontsize": 9,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "svg.hashsalt": "calibration",  # the same figure gives the same bytes
    "text.parse_math": False,  # text from files (bank names) is text, never mathtext
}
MIN_TEXT_PT = 9  # the smallest text of any figure (tests/calibration/test_plots.py)
_GRID = {"color": "#e3e7eb", "linewidth": 0.6}
_INK, _ACCENT, _WARM, _MUTED = "#1d2733", "#1f5f8b", "#b5542a", "#8a96a3"


# Part of the cache key: change it when the drawing changes.
FIGURES_VERSION = 5


def plate_figures(result: dict, *, print_: bool = False) -> dict:
    """Figure 3 and each diameter's Figure 5 of a stored result document.

    A stored reduction never changes, so its figures are drawn once and kept
    in the figures cache (``CACHES["figures"]``: the database's, shared by every server), keyed
    by the document's own SHA-256. The page's drawing serves the print (``print_``) too: only the
    font's name differs.

    Returns
    -------
    dict
        ``figure3``: SVG text; ``diameters``: [(diameter dict, Figure 5 SVG text)].
    """
    digest = hashlib.sha256(json.dumps(result, sort_keys=True).encode()).hexdigest()
    key = f"plate-figures:{FIGURES_VERSION}:{digest}"
    cache = caches["figures"]
    figures = cache.get(key)
    if figures is None:
        figures = {"figure3": figure3_svg(result), "figure5": [figure5_svg(d) for d in result["diameters"]]}
        cache.set(key, figures, timeout=None)
    shown = _printed if print_ else str
    return {"figure3": shown(figures["figure3"]),
            "diameters": list(zip(result["diameters"], map(shown, figures["figure5"])))}


def fiducial_figure(fiducials: dict, coverage_factor: float = 2.0, *, print_: bool = False) -> list[str]:
    """``fiducial_svg``'s two panels, drawn once per document and kept in the figures cache."""
    digest = hashlib.sha256(json.dumps([fiducials, coverage_factor], sort_keys=True).encode()).hexdigest()
    key = f"fiducial-figure:{FIGURES_VERSION}:{digest}"
    cache = caches["figures"]
    panels = cache.get(key)
    if panels is None:
        panels = fiducial_svg(fiducials, coverage_factor)
        cache.set(key, panels, timeout=None)
    return [_printed(panel) for panel in panels] if print_ else panels


def semi_diagonal_figure(entries: list, *, print_: bool = False) -> str:
    """``semi_diagonal_svg``, drawn once per document and kept in the figures cache."""
    digest = hashlib.sha256(json.dumps(entries, sort_keys=True).encode()).hexdigest()
    key = f"semi-diagonal-figure:{FIGURES_VERSION}:{digest}"
    cache = caches["figures"]
    svg = cache.get(key)
    if svg is None:
        svg = semi_diagonal_svg(entries)
        cache.set(key, svg, timeout=None)
    return _printed(svg) if print_ else svg


def semi_diagonal_svg(entries: list) -> str:
    """The distortion along each semi-diagonal (the document's "distortion_semi_diagonals") against the field
    angle, each with its 95 % interval as a band, and their mean dashed: where the lens's diameters differ,
    the curves a person compares."""
    colours = (_ACCENT, _WARM, "#3c7d3a", "#7b4fa0")
    with DRAWING, rc_context(_STYLE):
        figure = Figure(figsize=(4.4, 2.8))
        axes = figure.add_subplot()
        lines = [entry for entry in entries if entry["azimuth_deg"] is not None]
        for colour, entry in zip(colours * 2, lines):
            beta = [0.0] + [row["beta_deg"] for row in entry["distortion"]]
            value = [0.0] + [row["mm"]["value"] * 1000 for row in entry["distortion"]]
            half = [0.0] + [row["mm"].get("expanded_uncertainty", 2 * row["mm"]["standard_uncertainty"]) * 1000
                            for row in entry["distortion"]]
            axes.fill_between(beta, [v - h for v, h in zip(value, half)], [v + h for v, h in zip(value, half)],
                              color=colour, alpha=0.12, linewidth=0)
            axes.plot(beta, value, "-o", color=colour, markersize=3, linewidth=1.2,
                      label=f"{entry['azimuth_deg']:g}°")
        mean = next((entry for entry in entries if entry["azimuth_deg"] is None), None)
        if mean is not None:
            axes.plot([0.0] + [row["beta_deg"] for row in mean["distortion"]],
                      [0.0] + [row["mm"]["value"] * 1000 for row in mean["distortion"]], "--", color=_INK,
                      linewidth=1.0, label="mean")
        axes.axhline(0.0, color=_MUTED, linewidth=0.6)
        axes.set_xlabel("field angle β (°)")
        axes.set_ylabel("distortion (µm)")
        axes.grid(True, **_GRID)
        axes.legend(loc="best", frameon=False, ncol=3, title="semi-diagonal at azimuth", title_fontsize=9)
        figure.subplots_adjust(left=0.17, right=0.97, bottom=0.17, top=0.96)
        return _svg(figure)


def figure5_svg(diameter: dict) -> str:
    """Figure 5 of one diameter: distortion against beta, first bank at negative angles.

    Curve 1 (open circles): the measured distortion, column 1 of Table 8.
    Curve 2 (triangles): minus column 2, the distortion the tipping produced.
    Curve 3 (closed circles): column 3, the compensated distortion (1 - 2).
    """
    first, second = diameter["banks"]
    rows = sorted(diameter["table8"], key=lambda row: _signed_beta(row, first))
    beta = [_signed_beta(row, first) for row in rows]
    with DRAWING, rc_context(_STYLE):
        figure = Figure(figsize=(4.4, 3.1))
        axes = figure.add_subplot()
        axes.axhline(0, color=_MUTED, linewidth=0.8)
        axes.axvline(0, color=_MUTED, linewidth=0.8)
        axes.plot(beta, [row["measured_mm"] for row in rows], "o-", color=_INK, markerfacecolor="white",
                  linewidth=1, markersize=5, label="1 measured")
        axes.plot(beta, [-row["tipping_mm"] for row in rows], "^--", color=_WARM, linewidth=1, markersize=5,
                  label="2 tipping")
        axes.plot(beta, [row["compensated_mm"] for row in rows], "o-", color=_ACCENT, linewidth=1.4, markersize=5,
                  label="3 compensated")
        axes.set_xlabel(f"\u03b2 (\u00b0): bank {first} negative, bank {second} positive")
        axes.set_ylabel("distortion (mm)")
        axes.set_xticks(range(-45, 46, 15))
        axes.yaxis.set_major_locator(MaxNLocator(5))
        axes.grid(True, **_GRID)
        # above the axes, in one row: never over a curve
        axes.legend(loc="lower left", bbox_to_anchor=(-0.02, 1.0), ncol=3, frameon=False, handlelength=1.8,
                    columnspacing=1.0, borderaxespad=0.3, handletextpad=0.4)
        figure.subplots_adjust(left=0.17, right=0.97, bottom=0.16, top=0.87)
        return _svg(figure)


def figure3_svg(result: dict) -> str:
    return _svg(figure3(result))


def figure3(result: dict) -> Figure:
    """Figure 3 of a plate: the fiducial axes, the diameters, each diameter's component c of the tipping
    along it, the resultant d and its components along the fiducial axes (x toward A, y toward C).
    The labels are placed where they meet no other label and no line (``_place``)."""
    x, y = result["tipping"]["center_image_mm"]["x"], result["tipping"]["center_image_mm"]["y"]
    size = max(math.hypot(x, y), *(abs(d["f_tan_epsilon_mm"]) for d in result["diameters"]), 0.05)
    reach = 1.45 * size
    with DRAWING, rc_context(_STYLE):
        figure = Figure(figsize=(4.4, 4.4))
        axes = figure.add_subplot()
        axes.set_aspect("equal")
        axes.set_xlim(-reach, reach)
        axes.set_ylim(-reach, reach)
        for spine in axes.spines.values():
            spine.set_visible(False)
        axes.set_xticks([])
        axes.set_yticks([])
        segments, arrows = [], []  # what a label should not cross, and must not, in data coordinates

        def line(start, end, **style):
            axes.plot([start[0], end[0]], [start[1], end[1]], **style)
            segments.append((start, end))

        def arrow(start, end, color, width):
            _arrow(axes, start, end, color, width)
            arrows.append((start, end))

        # the fiducial axes A-B and C-D, their marks at the ends
        line((-reach, 0), (reach, 0), color=_MUTED, linewidth=0.9)
        line((0, -reach), (0, reach), color=_MUTED, linewidth=0.9)
        for label, (lx, ly) in {"A": (1, 0), "B": (-1, 0), "C": (0, 1), "D": (0, -1)}.items():
            axes.annotate(label, (lx * reach * 0.95, ly * reach * 0.95), ha="center", va="center",
                          fontsize=11, fontweight="bold", color=_INK,
                          bbox={"boxstyle": "circle,pad=0.2", "fc": "white", "ec": _MUTED})
        labels = []  # (text, anchor, style), placed after every line is drawn
        for diameter in result["diameters"]:
            first, second = diameter["banks"]
            angle = math.radians(diameter["second_bank_azimuth_deg"])
            ux, uy = math.cos(angle), math.sin(angle)
            line((-ux * reach * 0.8, -uy * reach * 0.8), (ux * reach * 0.8, uy * reach * 0.8), color=_MUTED,
                 linewidth=0.7, linestyle=(0, (6, 3)))
            labels += [(second, (ux * reach * 0.8, uy * reach * 0.8), {"color": _MUTED}),
                       (first, (-ux * reach * 0.8, -uy * reach * 0.8), {"color": _MUTED})]
            c = diameter["f_tan_epsilon_mm"]
            arrow((0, 0), (c * ux, c * uy), _WARM, 1.4)
            labels.append((f"{first}-{second}: {c:.3f}", [(t * c * ux, t * c * uy) for t in (0.5, 0.75, 0.25, 1.0)],
                           {"color": _WARM}))
        # the resultant and its components along the fiducial axes
        line((x, 0), (x, y), color=_ACCENT, linewidth=0.8, linestyle=":")
        line((0, y), (x, y), color=_ACCENT, linewidth=0.8, linestyle=":")
        arrow((0, 0), (x, y), _ACCENT, 2.0)
        axes.plot([0], [0], "o", color=_INK, markersize=3)
        labels = [(f"central image\nd = {math.hypot(x, y):.3f} mm", (x, y), {"color": _ACCENT, "fontweight": "bold"}),
                  *labels,
                  (f"{abs(x):.3f} toward {'A' if x >= 0 else 'B'}", [(t * x, y) for t in (0.5, 0.25, 0.75)],
                   {"color": _ACCENT}),
                  (f"{abs(y):.3f} toward {'C' if y >= 0 else 'D'}", [(x, t * y) for t in (0.5, 0.25, 0.75)],
                   {"color": _ACCENT}),
                  ("point of symmetry", (0, 0), {"color": _INK})]
        figure.subplots_adjust(left=0.02, right=0.98, bottom=0.02, top=0.98)  # before the labels are placed
        _place(figure, axes, labels, segments, arrows)
        return figure


def _place(figure: Figure, axes, labels, segments, arrows=()) -> None:
    """Annotate each of ``labels`` (text, anchor or list of anchors in data coordinates, style), in order,
    at the first of the places around an anchor (nearest first) where its box meets no text already there,
    no arrow and no segment (the guide lines) and stays inside the figure; failing that, where it meets the
    fewest, a text, an arrow or the edge counting ten times a guide line, which the label's white halo
    keeps legible. Each label is measured once; its places are worked out from its size."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.transforms import Bbox

    renderer = FigureCanvasAgg(figure).get_renderer()
    figure.draw_without_rendering()  # the aspect applied, the circled marks' patches in place
    points = figure.dpi / 72
    pad = 3 * points  # three points of clear space
    display = axes.transData.transform
    lines = [(display(a), display(b)) for a, b in segments]
    hard = [(display(a), display(b)) for a, b in arrows]
    taken = [_box(text, renderer) for text in axes.texts if text.get_text()]
    inside = figure.bbox.padded(-pad)
    halo = {"boxstyle": "square,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.85}
    for text, anchors, style in labels:
        anchors = anchors if isinstance(anchors, list) else [anchors]
        sample = axes.annotate(text, anchors[0], **style)
        extent = sample.get_window_extent(renderer)
        sample.remove()
        edge = 0.1 * sample.get_fontsize() * points + pad  # the halo and the clear space
        width, height = extent.width + 2 * edge, extent.height + 2 * edge
        best = None
        for anchor, dx, dy in _places(anchors):
            ax, ay = display(anchor)
            ha = "left" if dx > 0.5 else "right" if dx < -0.5 else "center"
            va = "bottom" if dy > 0.5 else "top" if dy < -0.5 else "center"
            # the text starts (left), centres or ends (right) at the offset; its box is wider by edge
            box = Bbox.from_bounds(ax + dx * points - {"left": edge, "center": width / 2, "right": width - edge}[ha],
                                   ay + dy * points - {"bottom": edge, "center": height / 2, "top": height - edge}[va],
                                   width, height)
            clashes = (10 * sum(box.overlaps(other) for other in taken) + sum(_crosses(box, *s) for s in lines)
                       + 10 * sum(_crosses(box, *s) for s in hard)
                       + 10 * (not (inside.contains(box.x0, box.y0) and inside.contains(box.x1, box.y1))))
            if best is None or clashes < best[0]:
                best = (clashes, {"xy": anchor, "xytext": (dx, dy), "ha": ha, "va": va}, box)
            if clashes == 0:
                break
        axes.annotate(text, textcoords="offset points", **best[1], **style, bbox=halo)
        taken.append(best[2])


def _places(anchors):
    """Offsets (points) around each anchor: nearest first, in sixteen directions."""
    for distance in (4, 9, 15, 22, 30, 40, 52):
        for anchor in anchors:
            for step in range(16):
                turn = math.radians(22.5 * step)
                yield anchor, distance * math.cos(turn), distance * math.sin(turn)


def _box(text, renderer):
    """A text's extent on the figure, with its bbox patch (the circled marks) where it has one."""
    patch = text.get_bbox_patch()
    return (patch or text).get_window_extent(renderer)


def _crosses(box, start, end) -> bool:
    """Whether the segment from ``start`` to ``end`` meets the box (Liang-Barsky clipping)."""
    (x0, y0), (x1, y1) = start, end
    dx, dy = x1 - x0, y1 - y0
    low, high = 0.0, 1.0
    for p, q in ((-dx, x0 - box.x0), (dx, box.x1 - x0), (-dy, y0 - box.y0), (dy, box.y1 - y0)):
        if p == 0:
            if q < 0:
                return False
        else:
            t = q / p
            if p < 0:
                low = max(low, t)
            else:
                high = min(high, t)
            if low > high:
                return False
    return True


def fiducial_svg(fiducials: dict, coverage_factor: float = 2.0) -> list[str]:
    """The fiducial frame of the certified document's ``fiducials``, in two figures side by side (one
    above the other on a phone): the marks to scale with lines A-B and C-D and the fiducial centre FC;
    and the centre magnified (micrometres), with the PPA and the point of symmetry and their expanded
    uncertainties U as bars."""
    marks = {mark["name"]: (mark["x_mm"], mark["y_mm"]) for mark in fiducials["marks"]}
    with DRAWING, rc_context(_STYLE):
        figure = Figure(figsize=(3.7, 3.7))
        frame = figure.add_subplot()
        reach = 1.2 * max(max(abs(v) for v in point) for point in marks.values())
        frame.set_aspect("equal")
        frame.set_xlim(-reach, reach)
        frame.set_ylim(-reach, reach)
        frame.set_title("Fiducial marks (mm)")
        for first, second in (("A", "B"), ("C", "D")):
            (x1, y1), (x2, y2) = marks[first], marks[second]
            frame.plot([x1, x2], [y1, y2], color=_MUTED, linewidth=0.9)
        for name, (x, y) in marks.items():
            collimation = name in "ABCD"
            frame.plot([x], [y], "+" if collimation else "x", color=_INK if collimation else _ACCENT, markersize=7)
            outward = math.atan2(y, x)
            frame.annotate(name, (x, y), textcoords="offset points", xytext=(11 * math.cos(outward),
                                                                             11 * math.sin(outward)),
                           ha="center", va="center", fontweight="bold" if collimation else "normal",
                           color=_INK if collimation else _ACCENT)
        frame.plot([0], [0], "o", color=_WARM, markersize=3)
        frame.annotate("FC", (0, 0), textcoords="offset points", xytext=(6, 6), color=_WARM)
        figure.subplots_adjust(left=0.17, right=0.97, bottom=0.1, top=0.9)
        panels = [_svg(figure)]

        figure = Figure(figsize=(3.7, 3.7))
        centre = figure.add_subplot()
        centre.set_aspect("equal")
        centre.set_title("At the centre (µm from FC)")
        points = [("FC", (0.0, 0.0), None, _WARM)]
        for label, key, color in (("PPA", "ppa_mm", _ACCENT), ("PS", "point_of_symmetry_mm", _INK)):
            if fiducials.get(key):
                q = fiducials[key]
                # each axis's own U (k from its degrees of freedom; documents before 2.0: coverage_factor u)
                points.append((label, (q["x"]["value"] * 1000, q["y"]["value"] * 1000),
                               tuple(q[axis].get("expanded_uncertainty", q[axis]["standard_uncertainty"]
                                                 * coverage_factor) * 1000 for axis in "xy"), color))
        span = max([3.0] + [abs(v) + (u[i] if u else 0) for _, p, u, _ in points for i, v in enumerate(p)]) * 1.35
        centre.set_xlim(-span, span)
        centre.set_ylim(-span, span)
        centre.axhline(0, color=_MUTED, linewidth=0.7)
        centre.axvline(0, color=_MUTED, linewidth=0.7)
        centre.annotate("toward A", (span, 0), textcoords="offset points", xytext=(-2, 4), ha="right", color=_MUTED)
        centre.annotate("toward C", (0, span), textcoords="offset points", xytext=(4, -12), ha="left", color=_MUTED)
        segments = [((-span, 0), (span, 0)), ((0, -span), (0, span))]
        for _, (x, y), u, color in points:
            if u:
                centre.errorbar([x], [y], xerr=[u[0]], yerr=[u[1]], fmt="o", color=color, markersize=4,
                                capsize=3, linewidth=1)
                segments += [((x - u[0], y), (x + u[0], y)), ((x, y - u[1]), (x, y + u[1]))]
            else:
                centre.plot([x], [y], "o", color=color, markersize=4)
        centre.grid(True, **_GRID)
        figure.subplots_adjust(left=0.17, right=0.97, bottom=0.1, top=0.9)  # before the labels are placed
        _place(figure, centre, [(label, (x, y), {"color": color, "fontweight": "bold"})
                                for label, (x, y), _, color in points], segments)
        panels.append(_svg(figure))
        return panels


def cfl_trend_svg(points) -> str:
    """The certified CFL of a camera's calibrations against their dates (``selectors.CflPoint``), with U
    as bars; issued calibrations filled, drafts open. The axis spans at least three U about the values."""
    from matplotlib.dates import AutoDateLocator, DateFormatter

    with DRAWING, rc_context(_STYLE):
        figure = Figure(figsize=(4.4, 2.6))
        axes = figure.add_subplot()
        for issued, label in ((True, "issued"), (False, "not issued yet")):
            chosen = [p for p in points if p.issued == issued]
            if chosen:
                axes.errorbar([p.date for p in chosen], [p.cfl_mm for p in chosen],
                              yerr=[p.expanded_mm for p in chosen], fmt="o", capsize=3, color=_ACCENT,
                              markerfacecolor=_ACCENT if issued else "white", label=label)
        last = max(p.date for p in points)
        for p in points:  # the latest point's value to its left, inside the axes
            left = p.date == last and len(points) > 1
            axes.annotate(f"{p.cfl_mm:.3f}", (p.date, p.cfl_mm), textcoords="offset points",
                          xytext=(-7 if left else 7, 2), ha="right" if left else "left")
        values = [p.cfl_mm for p in points]
        widest = max(p.expanded_mm for p in points)
        middle = (max(values) + min(values)) / 2
        half = max((max(values) - min(values)) / 2 + widest * 1.5, 3 * widest, 0.005)
        axes.set_ylim(middle - half, middle + half)
        axes.set_ylabel("CFL (mm)")
        axes.ticklabel_format(axis="y", useOffset=False)
        axes.yaxis.set_major_formatter("{x:.3f}")
        locator = AutoDateLocator(minticks=2, maxticks=4)
        axes.xaxis.set_major_locator(locator)
        axes.xaxis.set_major_formatter(DateFormatter("%Y-%m-%d"))  # dates only: no time of day
        dates = [p.date for p in points]
        if min(dates) == max(dates):
            import datetime

            axes.set_xlim(min(dates) - datetime.timedelta(days=15), max(dates) + datetime.timedelta(days=15))
        axes.grid(True, **_GRID)
        axes.margins(x=0.2)  # room for the value beside the last point
        axes.legend(loc="best", frameon=False)
        figure.subplots_adjust(left=0.19, right=0.97, bottom=0.2, top=0.95)
        return _svg(figure)


def _signed_beta(row: dict, first_bank: str) -> float:
    return -row["beta_deg"] if row["bank"] == first_bank else row["beta_deg"]


def _arrow(axes, start, end, color, width):  # an annotation with no text: its arrow
    axes.annotate("", xy=end, xytext=start,
                  arrowprops={"arrowstyle": "-|>", "color": color, "linewidth": width, "shrinkA": 0, "shrinkB": 0})


def _printed(svg: str) -> str:
    """A figure for the certificate, which embeds its own copy of DejaVu Sans under this name."""
    return svg.replace("font-family: 'DejaVu Sans'", "font-family: 'Cert Sans'")


def _svg(figure: Figure) -> str:
    buffer = io.StringIO()
    with DRAWING, rc_context(_STYLE):  # text as text, and the hash salt: read when the figure is written
        FigureCanvasSVG(figure).print_svg(buffer, metadata={"Date": None})
    text = buffer.getvalue()
    # Inline in HTML: no XML prolog or DOCTYPE; scale with the page.
    text = text[text.index("<svg"):]
    # Several figures share a page: each figure's ids (matplotlib names them figure_1, axes_1, and its
    # clip paths by their shape) get a prefix of the figure's own, and its references follow.
    prefix = "f" + hashlib.sha256(text.encode()).hexdigest()[:10]
    text = re.sub(r'\bid="([^"]+)"', rf'id="{prefix}-\1"', text)
    text = re.sub(r"url\(#([^)]+)\)", rf"url(#{prefix}-\1)", text)
    text = re.sub(r'href="#([^"]+)"', rf'href="#{prefix}-\1"', text)
    text = _markers_as_paths(text)
    return re.sub(r'<svg([^>]*?) width="[^"]*" height="[^"]*"', r'<svg\1 class="plot"', text, count=1)


_MARKER = re.compile(r'<path id="([^"]+)" d="([^"]*)" style="([^"]*)"/>')
_USE = re.compile(r'<use xlink:href="#([^"]+)" x="([^"]+)" y="([^"]+)" style="([^"]*)"/>')
_USES = re.compile(rf"(?:\s*{_USE.pattern})+")  # a run of them


def _markers_as_paths(svg: str) -> str:
    """Each run of markers (matplotlib writes one ``<use>`` per point and tick) as one path.

    The same shapes at the same places, in one element per curve instead of one per point: the
    certificate's typesetter draws a ``<use>`` at about half a millisecond, most of a Figure 5's cost.
    A marker whose path is not made of absolute M, L, C and z commands stays a ``<use>``.
    """
    markers = {name: (d, style) for name, d, style in _MARKER.findall(svg)}

    def moved(d: str, x: float, y: float) -> str | None:
        out, numbers = [], 0
        for token in re.findall(r"[A-Za-z]|[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?", d):
            if token.isalpha():
                if token not in "MLCz":
                    return None
                out.append(token)
            else:
                out.append(f"{float(token) + (x if numbers % 2 == 0 else y):.6g}")
                numbers += 1
        return " ".join(out)

    def run(match: re.Match) -> str:
        uses = _USE.findall(match.group(0))
        if len({(name, style) for name, _, _, style in uses}) != 1 or uses[0][0] not in markers:
            return match.group(0)
        d, own = markers[uses[0][0]]
        parts = [moved(d, float(x), float(y)) for _, x, y, _ in uses]
        if None in parts:
            return match.group(0)
        # the marker's own style wins over the use's, as it would over what a <use> passes on
        return f'\n<path d="{" ".join(parts)}" style="{uses[0][3]}; {own}"/>'

    return _USES.sub(run, svg)
