"""Numbers as the pages, the certificate and the DCC print them: mm to 0.001, angles to 0.0001 degree, µm to
0.1, a true minus sign, the expanded uncertainty and its basis. Plain functions; the templates reach them as
filters (calibration/templatetags/reduction_format.py)."""

import re


def fixed(value, places: int) -> str:
    """A number to ``places`` decimals as every page prints it: a true minus sign, no "−0.000", "–" for none."""
    if value is None or value == "":
        return "–"
    value = float(value)
    if round(value, places) == 0:
        value = 0.0  # no "-0.000"
    return f"{value:.{places}f}".replace("-", "\u2212")


def mm(value):
    return fixed(value, 3)


def mm4(value):
    """A length to 0.0001 mm, one digit more than the certified figures: only where a difference needs it,
    and the page says so."""
    return fixed(value, 4)


def deg(value):
    return fixed(value, 4)


def beta(value):
    """A nominal field angle in a column: one decimal (7.5, 15.0, 22.5), so that the column aligns; three
    where the angle needs them."""
    if value is None or value == "":
        return "–"
    value = float(value)
    return f"{value:.1f}" if abs(value * 10 - round(value * 10)) < 1e-9 else f"{value:.3f}"


def minutes(value):
    """Degrees shown as arc-minutes."""
    return fixed(None if value is None else float(value) * 60.0, 1)


def um(value):
    """Millimetres shown in micrometres, to 0.1 um."""
    return fixed(None if value is None else float(value) * 1000.0, 1)


def times(value, factor):
    return None if value is None else float(value) * float(factor)


def expanded(q):
    """A quantity's expanded uncertainty U = k u (documents before adjustment 2.0 printed k = 2)."""
    if not q:
        return None
    return q.get("expanded_uncertainty", 2.0 * q["standard_uncertainty"])


def basis(q):
    """The basis of a quantity's U: its k and the effective degrees of freedom k comes from."""
    if not q or "coverage_factor" not in q:
        return "k = 2"
    dof = q.get("effective_dof")
    text = f"k = {q['coverage_factor']:.2f}, ν = {'∞' if dof is None else (f'{dof:.1f}' if dof < 10 else f'{dof:.0f}')}"
    return text.replace(" = ", "\u00a0=\u00a0")  # "k = 2.02" and "ν = 38" never break


# The core's plain-text notation as the pages print it (its documents keep the plain text they were sealed
# with): whole words only ("deg" is a degree, "degrees" stays a word)
NOTATION = ((r"\(rho/f\)\^2", "(ρ/f)²"), (r"\bsigma0\^2", "σ̂₀²"), (r"\bsigma0\b", "σ̂₀"), (r"\bdegC\b", "°C"),
            (r"\bdeg\b", "°"), (r"\brho\b", "ρ"), (r"\bf\^2", "f²"), (r"\balpha\b", "α"), (r"\bepsilon\b", "ε"),
            (r" x u\(t\)", " × u(t)"), (r"(?<=[\s(:])-(?=\d)", "\u2212"))


def notation(text):
    """A budget line's source, unit or structure in the certificate's notation: ρ, σ̂₀, °C, not rho, sigma0,
    degC."""
    text = str(text)
    for plain, printed in NOTATION:
        text = re.sub(plain, printed, text)
    return text


def minus(text):
    """A number already formatted (floatformat) with a true minus sign."""
    return str(text).replace("-", "\u2212")


def fixed1(value):
    """A figure already in µm (a distortion, U) to 0.1, with a true minus sign."""
    return fixed(value, 1)


def fixed2(value):
    """A dimensionless figure (E_n, sigma0) to 0.01, with a true minus sign."""
    return fixed(value, 2)


def fixed3(value):
    """A dimensionless figure (a correlation) to 0.001, with a true minus sign."""
    return fixed(value, 3)


def sci(value, places=4):
    """A coefficient in scientific notation, with a true minus sign: 2.2461e−07."""
    if value is None or value == "":
        return "–"
    return f"{float(value):.{int(places)}e}".replace("-", "\u2212")


def along_diagonals(entries):
    """The semi-diagonals themselves, without their mean (its azimuth is None)."""
    return [entry for entry in entries or () if entry["azimuth_deg"] is not None]


def semi_diagonal(entry):
    """A semi-diagonal's name: its azimuth in the fiducial frame and the marks it lies between ("45° (A–C)")."""
    if entry.get("azimuth_deg") is None:
        return "Mean"
    azimuth = float(entry["azimuth_deg"]) % 360.0
    return f"{azimuth:g}° ({('A–C', 'C–B', 'B–D', 'D–A')[int(azimuth // 90) % 4]})"


def measured_by(entry):
    """Which plates' banks measured a semi-diagonal: "IV at 0°, III at 180°"."""
    return ", ".join(f"{m['bank']} at {m['orientation_deg']:g}°" for m in entry["measured_by"])


def departure_arcsec(angle_deg):
    """An angle's departure from 90 degrees in seconds of arc: "+20.0″ from 90°"."""
    if angle_deg is None:
        return ""
    return f"{(float(angle_deg) - 90.0) * 3600:+.1f}″ from 90°".replace("-", "\u2212")


SUPERSCRIPTS = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def unit(text):
    """A unit as printed: "mm^-2" as mm⁻²."""
    base, _, power = str(text).partition("^")
    return base + power.translate(SUPERSCRIPTS)


def rss_xy(point):
    """The root sum of squares of a point's x and y standard uncertainties (the budget's convention)."""
    if not point:
        return None
    return (point["x"]["standard_uncertainty"] ** 2 + point["y"]["standard_uncertainty"] ** 2) ** 0.5
