"""Tables 5 and 8 of a diameter as aligned plain text, from the result document, for the command
line (``manage.py reduce``). The certificate typesets its own (``reports.typeset``).
"""

WIDTH = 11


def cell(value, places: int, minus: str = "-") -> str:
    if isinstance(value, str):
        return value
    if round(value, places) == 0:
        value = 0.0  # no "-0.000"
    return f"{value:.{places}f}".replace("-", minus)


def row(cells, places: int = 4, minus: str = "-", width: int = WIDTH) -> str:
    return "".join(cell(c, places, minus).rjust(width) for c in cells).rstrip()


def table5_lines(diameter: dict) -> list[str]:
    """Table 5: beta, D of each side, half their difference and f tan epsilon; fit angles marked *."""
    first, second = diameter["banks"]
    lines = [
        row(["beta", f"D {first}", f"D {second}", "(D2-D1)/2", "f tan eps"]),
        row(["deg", "mm", "mm", "mm", "mm"]),
    ]
    for r in diameter["rows"]:
        lines.append(row([f"{r['beta_deg']:g}{'*' if r['used'] else ' '}", r["d_first_mm"], r["d_second_mm"],
                          r["half_difference_mm"], r["f_tan_epsilon_mm"]]))
    lines.append(row(["mean*", "", "", "", diameter["f_tan_epsilon_mm"]]))
    return lines


def table8_lines(diameter: dict) -> list[str]:
    """Table 8: the seven columns of METHOD.md step 5, side a downward, then side b upward."""
    lines = [
        row(["bank", "beta", "(1) D", "(2) tip", "(3) comp", "(4) mean", "(5) dep", "(6) dF t", "(7) CFL"]),
        row(["", "deg", "measured", "", "(1)+(2)", "of (3)", "(3)-(4)", "", "(4)+(6)"]),
    ]
    for r in diameter["table8"]:
        lines.append(row([r["bank"], f"{r['beta_deg']:g}", r["measured_mm"], r["tipping_mm"], r["compensated_mm"],
                          r["averaged_mm"], r["departure_mm"], r["cfl_shift_mm"], r["cfl_distortion_mm"]]))
    return lines
