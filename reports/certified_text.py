"""The certified figures of a calibration adjustment as aligned plain text.

The layout of ``manage.py certify``: what a certificate would state, from the
document of ``CalibrationAdjustment.to_dict()``. Every figure is given with one
expanded uncertainty U = k u, k from its effective degrees of freedom.
"""

from calibration.reduction.text_tables import cell
from common.numbers import expanded


def basis(q: dict) -> str:
    """k and the degrees of freedom it comes from (documents before adjustment 2.0 printed k = 2)."""
    if "coverage_factor" not in q:
        return "k = 2"
    dof = q.get("effective_dof")
    return f"k = {q['coverage_factor']:.2f}, nu = {'inf' if dof is None else dof_text(dof)}"


def dof_text(dof: float) -> str:
    """Degrees of freedom as k depends on them: one decimal below 10 (nu = 1.3 gives k = 7.4, not nu = 1's 12.7)."""
    return f"{dof:.1f}" if dof < 10 else f"{dof:.0f}"


def certified_lines(document: dict) -> list[str]:
    check = document["model_check"]

    def quantity(label, q, unit, places=4, factor=1.0):
        value, u = q["value"] * factor, q["standard_uncertainty"] * factor
        return (f"  {label:<34}{cell(value, places):>12} {unit:<4} U {cell(expanded(q) * factor, places):>8}"
                f"   ({basis(q)}; u {cell(u, places)})")

    lines = [
        f"Certified figures  (CFL criterion {document['cfl_criterion']}, {len(document['plates'])} plate(s); "
        f"{document['method']})",
        f"  {document.get('expanded_uncertainty_basis', 'U = 2 u')}",
        quantity("calibrated focal length (CFL)", document["cfl_mm"], "mm"),
        quantity("principal distance f", document["principal_distance_mm"], "mm"),
    ]
    pos = document["point_of_symmetry_mm"]
    if pos is None:
        lines.append("  point of symmetry from the PPA      not determined: the plates span one orientation "
                     "(in the fiducial frame below, with fiducial files)")
    else:
        lines.append(quantity("point of symmetry x (from PPA)", pos["x"], "mm"))
        lines.append(quantity("point of symmetry y (from PPA)", pos["y"], "mm"))
        lines += region_lines(pos.get("region_95"))
    tipping = document["tipping"]
    azimuth = tipping.get("azimuth")
    if tipping["azimuth_deg"] is None:
        toward = "no azimuth: |T| < 2 u"
    elif azimuth:
        toward = f"azimuth {azimuth['value']:.1f} deg, U {expanded(azimuth):.1f} deg"
    else:
        toward = f"azimuth {tipping['azimuth_deg']:.1f} deg"
    lines.append(quantity("tipping of the set-up (diagnostic)", tipping["epsilon_deg"], "'", 2, 60.0)
                 + f"   {toward} (calibrator frame)")
    lines += model_lines(document)
    lines += ["", "  Distortion referred to the CFL (radial, positive outward; the mean of the semi-diagonals)",
              "      beta        mm         U   basis"]
    for row in document["distortion"]:
        q = row["mm"]
        lines.append(f"  {row['beta_deg']:>8g}{cell(q['value'], 4):>10}{cell(expanded(q), 4):>10}   {basis(q)}")
    if document.get("distortion_at_angles"):
        lines += ["", "  Distortion at the field angles, referred to the CFL (um)",
                  "      beta        um         U"]
        for row in document["distortion_at_angles"]:
            value_um, u_um = row["mm"]["value"] * 1000, expanded(row["mm"]) * 1000
            lines.append(f"  {row['beta_deg']:>8g}{value_um:>10.1f}{u_um:>10.1f}")
        asymmetric = document.get("distortion_model", {}).get("asymmetry_used")
        if asymmetric:
            lines.append("  The lens's diameters differ (2-theta term): the distortion per semi-diagonal is the "
                         "certified result; the mean curve and its CFL are derived from it.")
        for entry in document.get("distortion_semi_diagonals", []):
            name = ("mean of the semi-diagonals" if entry["azimuth_deg"] is None else
                    f"semi-diagonal {entry['azimuth_deg']:g} deg (" + ", ".join(
                        f"{m['bank']} at {m['orientation_deg']:g}" for m in entry["measured_by"]) + ")")
            lines.append(f"  {name}: " + "  ".join(
                f"{row['mm']['value'] * 1000:.1f} (U {expanded(row['mm']) * 1000:.1f})"
                for row in entry["distortion"]))
        lines += coefficient_lines(document["coefficients"])
    lines += fiducial_lines(document.get("fiducials"), quantity)
    width = max(len(line["source"]) for line in document["budget"]) + 2
    lines += ["", "  Uncertainty budget (standard uncertainties, mm)",
              f"  {'source':<{width}}{'u of source':>16}{'CFL':>9}{'D(max)':>9}{'PS':>9}"]
    for line in document["budget"]:
        ps = "-" if line["point_of_symmetry_mm"] is None else cell(line["point_of_symmetry_mm"], 4)
        lines.append(f"  {line['source']:<{width}}{line['standard_uncertainty']:>11.6g} {line['unit']:<4}"
                     f"{cell(line['cfl_mm'], 4):>9}{cell(line['distortion_max_angle_mm'], 4):>9}{ps:>9}")
    within = (document.get("between_plates") or {}).get("within_plates") if (
        document.get("between_plates") or {}).get("budgeted") else None
    scaled = (f"the adjustment's own share scaled by {check['uncertainty_scale']:.2f}" if within is None else
              f"the adjustment's own share scaled by {within['uncertainty_scale']:.2f} (within the plates) for the "
              f"CFL and distortion, {check['uncertainty_scale']:.2f} for the rest")
    verdict = (f"FAILED: the plates disagree with the model or the stated u; {scaled}" if check["failed"]
               else "passed")
    lines += ["", f"  Model check: sigma0 {check['sigma0']:.3f}, {check['dof']} degrees of freedom, "
              f"p = {check['p_value']:.3g}: {verdict}"]
    noise = document.get("reading_noise")
    if noise and noise.get("type_a_mm") is not None:
        lines.append(f"  u(r): stated {noise['stated_mm'] * 1000:.1f} um; Type A from the plates "
                     f"{noise['type_a_mm'] * 1000:.1f} um ({noise['type_a_dof']} degrees of freedom)")
    for plate in document["plates"]:
        rms_um = plate["residual_rms_mm"] * 1000
        lines.append(f"  plate at {plate['orientation_deg']:g} deg: residual RMS {rms_um:.1f} um")
    lines += between_plates_lines(document)
    lines += outlier_lines(document)
    return lines


def between_plates_lines(document: dict) -> list[str]:
    """Each plate adjusted alone beside the certified figures, with E_n, and whether their spread is budgeted."""
    between = document.get("between_plates")
    if not between:
        return []
    if between.get("note"):
        return ["", f"  Plates alone: {between['note']}"]
    lines = ["", "  Each plate adjusted alone (E_n against the certified figure, |E_n| > 1: they disagree)",
             "  plate at      CFL mm        U   E_n(CFL)   tip '   sigma0"]
    for plate in document["plates"]:
        alone = plate.get("alone")
        if not alone:
            continue
        cfl = alone["cfl_mm"]
        lines.append(f"  {plate['orientation_deg']:>6g} deg{cfl['value']:>12.4f}{expanded(cfl):>9.4f}"
                     f"{alone['en']['cfl']:>+11.2f}{alone['epsilon_deg']['value'] * 60:>8.2f}{alone['sigma0']:>9.2f}")
    cfl = between["cfl"] or {}
    verdict = (f"their spread is budgeted (DerSimonian-Laird tau {cfl.get('tau_mm', 0.0) * 1000:.1f} um on the CFL, "
               f"{between['dof']} degree(s) of freedom)" if between["budgeted"] else "no spread budgeted")
    q, p_value = cfl.get("q", float("nan")), cfl.get("p_value", float("nan"))
    lines.append(f"  Cochran's Q on the CFL {q:.2f}, p = {p_value:.2g} (level {between['level']:.2g}): {verdict}")
    return lines


def outlier_lines(document: dict) -> list[str]:
    """What the blunder test names, or that it names nothing."""
    test = document.get("outlier_test")
    if not test:
        return []
    lines = ["", f"  Blunder test ({test['statistic']}, {test['statement']})"]
    if not document["outliers"]:
        largest = test.get("largest") or {}
        if largest:
            lines.append(f"  nothing named; the largest is {largest['file']} line {largest['line']}, bank "
                         f"{largest['bank']} at {largest['beta_deg']:g} deg: {largest['w']:.2f} "
                         f"(critical {largest['critical_value']:.2f})")
        return lines
    for item in document["outliers"]:
        lines.append(f"  NAMED: plate at {item['orientation_deg']:g} deg, {item['file']} line {item['line']}, bank "
                     f"{item['bank']} at {item['beta_deg']:g} deg: {item['error_mm'] * 1000:+.1f} um from the "
                     f"other readings ({item['w']:.2f} > {item['critical_value']:.2f})")
    return lines


def region_lines(region: dict | None) -> list[str]:
    if not region:
        return []
    major, minor = (axis * 1000 for axis in region["semi_axes_mm"])
    return [f"  95 % region: ellipse, semi-axes {major:.1f} and {minor:.1f} um, major axis at "
            f"{region['orientation_deg']:.0f} deg from +x"]


def model_lines(document: dict) -> list[str]:
    """Which distortion terms were used and the test that chose them."""
    selection = document.get("distortion_model", {}).get("selection")
    if not selection:
        return []
    lines = ["", f"  Distortion model: {', '.join(selection['terms'])} (asymmetry: {selection['asymmetry']})"]
    test = selection.get("test")
    if test and "statistic" in test:
        statistic = "inf" if test["statistic"] is None else f"{test['statistic']:.1f}"
        p = "-" if test["p_value"] is None else f"{test['p_value']:.2g}"
        lines.append(f"  {test['name']}: F = {statistic} on ({test['dof'][0]}, {test['dof'][1]}) dof, p = {p} at "
                     f"level {test['level']:g}; sigma0 radial {test['sigma0_radial']:.2f}, with 2-theta "
                     f"{test['sigma0_with_asymmetry']:.2f}")
    elif test:
        lines.append(f"  2-theta term {test['note']}")
    if selection.get("asymmetry_used"):
        amplitude = document.get("asymmetry_at_angles", [])
        lines.append("  2-theta term 100 (e3 s^3 + e5 s^5) sin 2 theta (um): " + "  ".join(
            f"{row['beta_deg']:g}: {row['mm']['value'] * 1000:.1f} (U {expanded(row['mm']) * 1000:.1f})"
            for row in amplitude))
        lines.append(f"  {selection['orientation_note']}")
    return lines


def coefficient_lines(coefficients: dict) -> list[str]:
    lines = ["", "  Coefficients: " + coefficients["polynomial"],
             "  (as displacements; the USGS correction convention states them with the opposite sign)",
             f"  {'':<4}{'displacement':>14} {'':<6} {'U':>10} {'correction':>14}"]
    corrections = coefficients.get("correction_convention", {})
    for name, unit in coefficients["units"].items():
        q = coefficients[name]
        correction = corrections.get(name, -q["value"])
        lines.append(f"  {name:<4}{q['value']:>14.6e} {unit:<6} {expanded(q):>10.3e} {correction:>14.6e}")
    correlation = coefficients.get("correlation")
    if correlation:
        lines.append("  correlation " + "  ".join(f"{name:>6}" for name in correlation["names"]))
        for name, row in zip(correlation["names"], correlation["matrix"]):
            lines.append(f"  {name:>11} " + "  ".join(f"{value:>6.3f}" for value in row))
    lines.append(f"  decentring: {coefficients['decentring']}")
    return lines


def fiducial_lines(fiducials: dict | None, quantity) -> list[str]:
    """The fiducial frame, the marks in it, and the PPA and point of symmetry in fiducial coordinates."""
    if fiducials is None:
        return []
    angle = fiducials["angle_between_lines_deg"]
    departure = {**angle, "value": angle["value"] - 90.0,
                 "interval_95": [bound - 90.0 for bound in angle["interval_95"]]}
    lines = ["", f"  Fiducials ({fiducials['plates_used']} plate(s); {fiducials['frame']})",
             quantity("angle between the lines - 90 deg", departure, "\"", 1, 3600.0),
             "      mark        x mm        y mm      U mm"]
    for mark in fiducials["marks"]:
        u = "" if "x" not in mark else cell(max(expanded(mark["x"]), expanded(mark["y"])), 4)
        lines.append(f"  {mark['name']:>8}{cell(mark['x_mm'], 3):>12}{cell(mark['y_mm'], 3):>12}{u:>10}")
    for d in fiducials["distances"]:
        u = f" (U {cell(expanded(d['quantity']), 4)})" if "quantity" in d else ""
        lines.append(f"  distance {d['from']}-{d['to']}: {cell(d['mm'], 3)} mm{u}")
    for label, key in (("PPA", "ppa_mm"), ("symmetry", "point_of_symmetry_mm")):
        if fiducials[key] is not None:
            lines += [quantity(f"{label} {axis}, fiducial frame", fiducials[key][axis], "mm", 4) for axis in "xy"]
            lines += region_lines(fiducials[key].get("region_95"))
    if not fiducials.get("ppa_determined", fiducials["ppa_separate_from_symmetry"]):
        lines.append("  PPA: " + (fiducials.get("ppa_statement") or "not determined with one orientation"))
    return lines
