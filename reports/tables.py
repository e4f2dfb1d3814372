"""The certificate's tables of figures, set as lines of text (reports/typeset.py).

Every table here holds figures only, one short cell each: WeasyPrint would lay out each cell as a box of
its own, which is most of a certificate's typesetting. The tables whose cells hold sentences (the facts,
the headline figures with their frames, the budget, the fiducial frame's quantities) stay HTML tables.
The pages show the same figures as HTML tables, from the same filters.
"""

from common.numbers import basis, beta, deg, expanded, fixed3, mm, sci, semi_diagonal, um, unit
from reports.typeset import Column, Span, typeset


def _angle(value) -> str:
    return f"{float(value):g}"


def by_angle(rows: list, label: str):
    """Figures at the field angles: a header of β, a row of values and a row of U (both in µm)."""
    columns = [Column(("Field angle β (°)",), "left")] + [Column((_angle(r["beta_deg"]),)) for r in rows]
    return typeset(columns, [[[f"{label} (µm)"] + [um(r["mm"]["value"]) for r in rows],
                              ["U (µm)"] + [um(expanded(r["mm"])) for r in rows]]])


def semi_diagonals(entries: list):
    """Table 1a: each semi-diagonal's distortion and its U, then their mean."""
    angles = entries[0]["distortion"]
    columns = [Column(("Semi-diagonal",), "left")] + [Column((_angle(r["beta_deg"]),)) for r in angles]
    return typeset(columns, [[[semi_diagonal(e)] + [um(r["mm"]["value"]) for r in e["distortion"]],
                              [f"U ({basis(e['distortion'][0]['mm'])})".replace("\u00a0", " ")]
                              + [um(expanded(r["mm"])) for r in e["distortion"]]] for e in entries])


def coefficients(c: dict):
    """Table 1b: K0 … K4, as a displacement, with U and the correction the USGS states."""
    columns = [Column(("Coefficient",), "left"), Column(("Displacement",)), Column(("Unit",), "left"),
               Column(("U",)), Column(("Correction",))]
    corrections = c["coefficients"].get("correction_convention")
    rows = []
    for name, unit_text in c["coefficients"]["units"].items():
        q = c["coefficients"].get(name)
        if not q or (not q["value"] and not q["standard_uncertainty"]):
            rows.append([name, Span("not estimated (not a term of the model)", 4)])
        else:
            rows.append([name, sci(q["value"]), unit(unit_text), sci(expanded(q), 2),
                         sci(corrections[name]) if corrections else "–"])
    return typeset(columns, [rows])


def correlation(matrix: dict):
    """The correlation of the coefficients, to 0.001."""
    names = matrix["names"]
    columns = [Column(("",), "left")] + [Column((name,)) for name in names]
    return typeset(columns, [[[name] + [fixed3(v) for v in row] for name, row in zip(names, matrix["matrix"])]])


def marks(f: dict):
    """The fiducial marks in the fiducial frame, with U."""
    columns = [Column(("Mark",), "left"), Column(("x (mm)",)), Column(("y (mm)",)), Column(("U (mm)",))]
    return typeset(columns, [[[m["name"], mm(m["x_mm"]), mm(m["y_mm"]), mm(expanded(m["x"])) if m.get("x") else "–"]
                              for m in f["marks"]]])


def resolving_power(readings: list):
    """The resolving power read at the field angles."""
    columns = [Column(("Field angle β (°)",), "left")] + [Column((_angle(r.beta_deg),)) for r in readings]
    return typeset(columns, [[["Radial (lines/mm)"] + [_angle(r.radial_lpmm) for r in readings],
                              ["Tangential (lines/mm)"] + [_angle(r.tangential_lpmm) for r in readings]]])


def table3(result: dict):
    """Table 3 of a plate: each diameter by Part 1, then the plate."""
    columns = [Column(("Diameter",), "left"), Column(("EFL", "(mm)")), Column(("EFL corrected", "(mm)")),
               Column(("f tan ε", "(mm)")), Column(("ε", "(°)")), Column(("CFL", "(mm)"))]
    rows = [["-".join(d["banks"]), mm(d["efl_mm"]), mm(d["efl_corrected_mm"]), mm(d["f_tan_epsilon_mm"]),
             deg(d["epsilon_deg"]), mm(d["cfl_mm"])] for d in result["diameters"]]
    tipping = result["tipping"]
    plate = [["Plate", mm(result["efl_mm"]), "", mm(tipping["f_tan_epsilon_mm"]), deg(tipping["epsilon_deg"]),
              mm(result["cfl_mm"])]]
    return typeset(columns, [rows, plate])


def table4(semi: dict):
    """Table 4 of a plate: the distortion of each semi-diagonal by Part 1 and their average (µm, as every
    distortion the certificate states; Washer's working Tables 5 and 8 keep his mm)."""
    columns = ([Column(("β", "(°)"), "decimal")] + [Column(("Semi-diagonal", bank)) for bank in semi["banks"]]
               + [Column(("Average", ""))])
    return typeset(columns, [[[beta(r["beta_deg"])] + [um(v) for v in r["values"]] + [um(r["average"])]
                              for r in semi["rows"]]])


def table5(d: dict):
    """Table 5 of a diameter (Washer): the tipping from opposite images, the fit angles ticked."""
    first, second = d["banks"]
    columns = [Column(("β", "(°)"), "decimal"), Column((f"D {first}", "(mm)")), Column((f"D {second}", "(mm)")),
               Column(("(D₂ − D₁)/2", "(mm)")), Column(("f tan ε", "(mm)")), Column(("Fit", ""), "left")]
    rows = [[f"{r['beta_deg']:g}", mm(r["d_first_mm"]), mm(r["d_second_mm"]), mm(r["half_difference_mm"]),
             mm(r["f_tan_epsilon_mm"]), "✓" if r["used"] else None] for r in d["rows"]]
    return typeset(columns, [rows, [[Span("Mean of the fit angles", 4), mm(d["f_tan_epsilon_mm"])]]])


def table8(d: dict):
    """Table 8 of a diameter (Washer): the distortion compensated for tipping, one group per bank."""
    columns = [Column(("β", "(°)"), "decimal"), Column(("(1)", "measured", "")), Column(("(2)", "tipping", "")),
               Column(("(3)", "compensated", "(1) + (2)")), Column(("(4)", "averaged", "of (3)")),
               Column(("(5)", "departure", "(3) − (4)")), Column(("(6)", "ΔF·tan β", "")),
               Column(("(7)", "re CFL", "(4) + (6)"))]
    groups: dict[str, list] = {}
    for r in d["table8"]:
        groups.setdefault(r["bank"], [[Span(f"Bank {r['bank']}", len(columns))]]).append(
            [f"{r['beta_deg']:g}"] + [mm(r[k]) for k in ("measured_mm", "tipping_mm", "compensated_mm", "averaged_mm",
                                                           "departure_mm", "cfl_shift_mm", "cfl_distortion_mm")])
    return typeset(columns, list(groups.values()))
