"""The issued PDF, read as a person would: its text and its pages as pictures."""

import io
import re
import subprocess

import numpy as np
import pytest
from PIL import Image
from pyhanko.pdf_utils.reader import PdfFileReader

from reports import services
from reports.pdf import ForbiddenFetch, StaticOnlyFetcher
from tests.factories import PASSWORD, accepted, new_calibration


def pdf_pages_text(pdf: bytes, tmp_path) -> list[str]:
    path = tmp_path / "certificate.pdf"
    path.write_bytes(pdf)
    text = subprocess.run(["pdftotext", "-layout", str(path), "-"], capture_output=True, check=True, text=True)
    return text.stdout.split("\f")[:-1]


def body_text(pages: list[str]) -> str:
    """The pages' text as one run of words without each page's running header and footer, so that
    a sentence broken by a page break reads whole."""
    def running(line):
        words = " ".join(line.split())
        footer = r"This certificate shall not be reproduced .* Page \d+ of \d+"
        header = r"Camera Calibration Laboratory Certificate (CAL-\d{4}-\d{4}|DRAFT)"
        return re.fullmatch(footer, words) is not None or re.fullmatch(header, words) is not None

    lines = [line for page in pages for line in page.splitlines() if not running(line)]
    return " ".join(" ".join(lines).split())


def test_pdf_text_has_number_pages_results_signatory_and_uncertainty(issued, tmp_path):
    pages = pdf_pages_text(bytes(issued.pdf), tmp_path)
    assert re.fullmatch(r"CAL-\d{4}-0001", issued.number)
    assert len(pages) >= 4
    for i, page in enumerate(pages, start=1):
        assert f"Certificate {issued.number}" in page, i
        assert f"Page {i} of {len(pages)}" in page, i
    text = "\n".join(pages)
    assert "Report of Calibration" in text
    # a coefficient outside the model is "not estimated", never 0 ± 0 (issue #22, 12)
    assert issued.certified.result["coefficients"]["K4"]["standard_uncertainty"] == 0
    assert re.search(r"K4\s+not estimated \(not a term of the model\)", text)
    certified = issued.certified.result
    assert issued.certified.calibration == issued.calibration
    cfl = certified["cfl_mm"]
    low, high = cfl["interval_95"]
    k, dof = cfl["coverage_factor"], "∞" if cfl["effective_dof"] is None else f"{cfl['effective_dof']:.0f}"
    # with the 2-theta term the CFL is the mean curve's (the label wraps: "..., of / the mean curve")
    assert re.search(rf"Calibrated focal length \(CFL\)(, of( the)?)?\s+{cfl['value']:.3f}\s+± "
                     rf"{cfl['expanded_uncertainty']:.3f}\s+mm\s+k\s=\s{k:.2f},\sν\s=\s{dof}\s+"
                     rf"{low:.3f} … {high:.3f}", text)
    assert cfl["expanded_uncertainty"] == pytest.approx(k * cfl["standard_uncertainty"])
    # the certificate's CFL is the core's adjustment of the seed plate's own files with the stored inputs
    assert cfl["value"] == pytest.approx(direct_adjustment(issued.certified.inputs)["cfl_mm"]["value"], abs=1e-9)
    assert "PoS from the PPA: not determined: every plate was exposed at one orientation" in " ".join(text.split())
    # Table 1: distortion referred to the certified CFL with U at every field angle
    rows = certified["distortion_at_angles"] or certified["distortion"]
    distortion = " ".join(f"{row['mm']['value'] * 1000:.1f}".replace("-", "−") for row in rows)
    assert distortion in " ".join(text.split())
    # Table 4 of plate 1A in µm, as every distortion the certificate states (#31, 4): the average at 30°
    from calibration import reduction as core

    semi = core.semi_diagonal_distortion(issued.calibration.plates.get().reductions.first().result)
    row = next(r for r in semi["rows"] if r["beta_deg"] == 30.0)
    values = [f"{v * 1000:.1f}".replace("-", "−") for v in [*row["values"], row["average"]]]
    assert "Table 4. Plate 1A: distortion of each semi-diagonal by Part 1 (µm)" in text
    assert re.search(r"30\.0\s+" + r"\s+".join(map(re.escape, values)), text), values
    # Table 8 of plate 1A, I-II side I at 45 degrees: columns 1-7 (true minus signs)
    assert re.search(r"Bank I\s+45\s+−0\.829\s+0\.677\s+−0\.151\s+−0\.172\s+0\.020\s+0\.058\s+−0\.114", text)
    flat = body_text(pages)  # phrases may wrap across lines and pages
    assert "Signed by Signatory Tester, Signatory" in flat
    assert "linear propagation (JCGM 100)" in flat and "Student t factor for a coverage probability of 95 %" in flat
    assert "Statement of uncertainty" in flat and "Uncertainty budget" in flat
    for line in certified["budget"]:  # a cell may wrap: its first two words stay together
        assert " ".join(line["source"].split()[:2]) in flat, line["source"]
    assert "model discrepancy" in flat
    # the budget in the certificate's notation, not the core's plain text (#31, 4)
    assert not any(plain in flat for plain in ("degC", "rho/f", "sigma0", "^2")), flat
    assert re.search(r"σ̂ ?₀ = \d", flat) and "(ρ/f)²" in flat
    assert "Model check: failed" in flat  # the seed plate at u(r) = 0.002 mm: sigma0 about 5
    assert "NBS multicollimator method" in flat
    assert "least-squares adjustment of the measured r of all 1 plate together" in flat
    assert "balanced criterion" in flat
    assert "positive outward" in flat and "+x toward collimation index marker A" in flat
    assert "A positive orientation ω turns the camera" in flat
    assert "Calibration report MC-2025-17" in flat  # traceability
    assert "The results relate only to the item calibrated." in flat
    assert all("shall not be reproduced except in full" in page for page in pages)  # every page's footer
    assert f"/verify/{issued.number}/" in flat
    assert f"End of certificate {issued.number}" in pages[-1]
    assert "bank,beta_deg,r_mm" in text and "II,45,153.690" in text  # the raw r-tables


def test_page_1_states_the_results_and_the_signature(issued, tmp_path):
    """Issue #22, 1: the CFL was on page 2 and the signature on page 11. Page 1 gives the certified CFL with U,
    the distortion at the field angles, the model check and the signature with the verification link; the
    supporting data start after it, in an appendix."""
    pages = pdf_pages_text(bytes(issued.pdf), tmp_path)
    first = " ".join(pages[0].split())
    certified = issued.certified.result
    cfl = certified["cfl_mm"]
    assert re.search(rf"Calibrated focal length \(CFL\)(, of the mean curve)? {cfl['value']:.3f} ± "
                     rf"{cfl['expanded_uncertainty']:.3f} mm "
                     rf"k = {cfl['coverage_factor']:.2f}", first), first
    rows = certified["distortion_at_angles"] or certified["distortion"]
    assert " ".join(f"{row['mm']['value'] * 1000:.1f}".replace("-", "−") for row in rows) in first
    assert "Model check: failed" in first and "Signed by Signatory Tester, Signatory" in first
    assert f"/verify/{issued.number}/" in first
    assert "Appendix A" not in first and "1. Customer and instrument" not in first
    assert "Appendix A. Plate 1A (orientation 0°)" in " ".join("\n".join(pages).split())
    assert sum("Signed by" in page for page in pages) == 1  # stated once


def test_pdf_pages_are_not_blank_and_the_plots_are_drawn(issued, tmp_path):
    path = tmp_path / "c.pdf"
    path.write_bytes(bytes(issued.pdf))
    pages = pdf_pages_text(bytes(issued.pdf), tmp_path)
    figure_page = next(i for i, page in enumerate(pages, start=1) if "Figure 5." in page)
    subprocess.run(["pdftoppm", "-r", "50", "-png", "-f", "1", "-l", str(figure_page), str(path), str(tmp_path / "p")],
                   check=True)
    first = np.asarray(Image.open(sorted(tmp_path.glob("p-*.png"))[0]).convert("RGB")).astype(int)
    assert (first.sum(axis=2) < 600).mean() > 0.01  # ink on the first page
    plotted = np.asarray(Image.open(sorted(tmp_path.glob("p-*.png"))[-1]).convert("RGB")).astype(int)
    # curve 2 of Figure 5 is drawn in the plots' warm colour (#b5542a), used nowhere else
    warm = (abs(plotted[..., 0] - 181) < 30) & (abs(plotted[..., 1] - 84) < 30) & (abs(plotted[..., 2] - 42) < 30)
    assert warm.sum() > 50


def empty_shares(pdf: bytes, tmp_path) -> list[float]:
    """Each page's empty band above its footer, as a share of the page's body (below the running header,
    above the footer): the last row of ink, read off the page drawn at 30 dpi. The SPECIMEN watermark and the
    table stripes are too light to count as ink."""
    path = tmp_path / "fill.pdf"
    path.write_bytes(pdf)
    subprocess.run(["pdftoppm", "-r", "30", "-gray", "-png", str(path), str(tmp_path / "fill")], check=True)
    shares = []
    for image in sorted(tmp_path.glob("fill-*.png")):
        page = np.asarray(Image.open(image).convert("L")).astype(float)
        top, bottom = int(page.shape[0] * 0.07), int(page.shape[0] * 0.925)
        ink = np.nonzero((page[top:bottom] < 150).any(axis=1))[0]
        shares.append(1.0 - (ink.max() + 1) / (bottom - top) if len(ink) else 1.0)
    return shares


def kept_whole(pages: list[str]) -> list[str]:
    """The headings of Tables 5 whose table and closing line are not on the heading's page (split tables)."""
    split = []
    for page in pages:
        flat = " ".join(page.split())
        for heading in re.findall(r"Table 5\. Plate \S+, diameter \S+", flat):
            after = flat[flat.index(heading):]
            if "Mean of the fit angles" not in after:
                split.append(heading)
    return split


def test_no_page_but_the_last_is_more_than_a_third_empty_and_tables_5_are_whole(issued, tmp_path):
    """#31, 9: page 5 was 80 % empty and a Table 5 ran over two pages without its header."""
    shares = empty_shares(bytes(issued.pdf), tmp_path)
    assert len(shares) >= 4 and max(shares[:-1]) <= 1 / 3, [f"{s:.0%}" for s in shares]
    pages = pdf_pages_text(bytes(issued.pdf), tmp_path)
    assert sum(len(re.findall(r"Table 5\. Plate", " ".join(p.split()))) for p in pages) == 2
    assert kept_whole(pages) == []


def new_sections_shown(text: str, document: dict) -> None:
    """The modern certificate's sections: the laboratory's address and the item statement, Tables 1-1b
    (field angles, semi-diagonals, coefficients), the conditions with the AWAR, and Table 1c with Figure 1
    (the fiducial frame and the document's fiducial figures)."""
    assert "1 Demo Road, Demo Town" in text and "The results relate only to the item calibrated." in text
    assert "Table 1. Radial distortion at the field angles, referred to the CFL (µm)" in text
    assert "Table 1a. Radial distortion along each semi-diagonal at the field angles (µm)" in text
    assert "Table 1b. Coefficients of the radial distortion" in text
    assert "Filter Wratten 12, wedge 4″" in text and "AWAR" in text
    mean = document["distortion_semi_diagonals"][-1]
    values = " ".join(f"{row['mm']['value'] * 1000:.1f}".replace("-", "−") for row in mean["distortion"])
    assert f"Mean {values}" in text
    fiducials = document["fiducials"]
    assert "Table 1c. Fiducial marks, the PPA and the point of symmetry in the fiducial frame" in text
    assert "Figure 1. The fiducial frame: the marks to scale" in text
    angle = fiducials["angle_between_lines_deg"]["value"]
    assert f"Angle between the lines A–B and C–D {angle:.5f}° ({(angle - 90) * 3600:+.1f}″ from 90°)" in text
    for key, label in (("ppa_mm", "PPA"), ("point_of_symmetry_mm", "Point of symmetry")):
        q = fiducials[key]["y"]
        shown = f"{q['value']:.3f}".replace("-", "−")
        assert f"{label} y (mm) {shown} {2 * q['standard_uncertainty']:.3f}" in text
    a = next(mark for mark in fiducials["marks"] if mark["name"] == "A")
    assert f"A {a['x_mm']:.3f} {a['y_mm']:.3f}".replace("-", "−") in text
    ab = next(d for d in fiducials["distances"] if (d["from"], d["to"]) == ("A", "B"))
    assert f"A–B {ab['mm']:.3f}" in text


def test_a_two_plate_certificate_certifies_the_point_of_symmetry(client, lab_setup, seed_dir, people, tmp_path):
    from calibration import services as lab

    calibration = new_calibration(lab_setup, seed_dir, people["tech"], plates=("1A", "2B"), fiducials=True)
    lab.record_update(obj=calibration.camera, fields={"format": "230 x 230 mm"}, user=people["tech"])
    lab.record_update(obj=calibration, user=people["tech"], fields={
        "filter_name": "Wratten 12", "filter_wedge_arcsec": 4.0, "resolving_power": [
            {"beta_deg": b, "radial_lpmm": r, "tangential_lpmm": t} for b, r, t in ((0.0, 56, 56), (30.0, 40, 32))]})
    client.force_login(people["tech"])
    draft = client.get(f"/calibrations/{calibration.pk}/preview.pdf")
    draft_text = body_text(pdf_pages_text(draft.content, tmp_path))
    certificate = services.certificate_issue(calibration=accepted(calibration, people), user=people["signatory"],
                                             password=PASSWORD)
    text = body_text(pdf_pages_text(bytes(certificate.pdf), tmp_path))
    # every section of the modern certificate, in the draft and in the issued certificate
    new_sections_shown(draft_text, certificate.certified.result)
    new_sections_shown(text, certificate.certified.result)
    # every figure described for a reader who cannot see it: Figure 1's two panels among them (#33, 3)
    from tests.reports.test_archival_pdf import alt_texts

    alts = alt_texts(bytes(certificate.pdf))
    assert all(alts) and len(alts) == 1 + 2 + 1 + 2 * 3, alts  # QR, Figure 1, 2; each plate's 3 and two 5
    assert "The fiducial marks to scale" in alts and "The centre of the fiducial frame magnified" in alts
    x = certificate.certified.result["point_of_symmetry_mm"]["x"]
    assert abs(x["value"]) < 0.01 and 2 * x["standard_uncertainty"] < 0.012  # micrometres, not a millimetre
    shown = f"{x['value']:.3f}".replace("-", "−").replace("−0.000", "0.000")  # the pages print no -0.000
    assert f"PoS x, from the PPA {shown} ± {x['expanded_uncertainty']:.3f} mm" in text
    assert "from the principal point of autocollimation (PPA)" in text
    assert "Plate 1A (orientation 0°)" in text and "Plate 2B (orientation 180°)" in text
    assert "Tip of the set-up ε (diagnostic) " in text
    assert "The tip of the set-up is a diagnostic of the calibrator set-up, not a property of the camera" in text
    # the note under Table 1a names the four semi-diagonals and closes cleanly (#31, 9: a stray "; )" followed)
    note = text.split("the mean of the plates that put a bank on it (")[1].split("µm, referred to the CFL")[0]
    inside = note.rsplit(")", 1)[0]
    assert inside.count(";") == 3 and "; )" not in note and note.rstrip().endswith(");")


def test_draft_preview_is_watermarked_and_not_stored(client, calibration, people, tmp_path):
    client.force_login(people["tech"])
    response = client.get(f"/calibrations/{calibration.pk}/preview.pdf")
    assert response.status_code == 200 and response["Content-Type"] == "application/pdf"
    text = "\n".join(pdf_pages_text(response.content, tmp_path))
    assert "DRAFT" in text and "not signed" in text
    assert calibration.certificates.count() == 0
    # tagged for a reader as the issued certificate is, but it claims no PDF/A: it is never kept (reports/pdf.py)
    reader = PdfFileReader(io.BytesIO(response.content))
    assert reader.root["/MarkInfo"]["/Marked"] and "/StructTreeRoot" in reader.root
    assert str(reader.root["/Lang"]) == "en" and "/Metadata" not in reader.root


def test_the_renderer_fetches_only_static_files():
    fetcher = StaticOnlyFetcher(fail_on_errors=True)
    assert fetcher.fetch("static:css/certificate.css").content_type == "text/css"
    for url in ("https://example.org/font.ttf", "file:///etc/passwd", "static:../config/settings/base.py",
                "static:nope.css"):
        with pytest.raises(ForbiddenFetch):
            fetcher.fetch(url)


def test_the_conditions_and_the_signatorys_title_are_printed_and_an_empty_one_is_left_out(calibration, people,
                                                                                          tmp_path):
    from accounts.models import StaffProfile
    from calibration import reduction as core
    from calibration import services as lab
    from tests.factories import issue

    readings = [{"beta_deg": b, "radial_lpmm": r, "tangential_lpmm": t}
                for b, r, t in ((0.0, 56.0, 56.0), (15.0, 50.0, 45.0), (30.0, 40.0, 32.0), (40.0, 30.0, 25.0))]
    lab.record_update(obj=calibration.camera, fields={"format": "230 x 230 mm"}, user=people["tech"])
    lab.record_update(obj=calibration, user=people["tech"], fields={
        "resolving_power": readings, "filter_name": "Wratten 12", "filter_wedge_arcsec": 4.0, "aperture": "f/5.6"})
    lab.record_create(model=StaffProfile, fields={"user": people["signatory"], "title": "Head of Calibration"})
    certificate = issue(calibration, people)
    text = " ".join("\n".join(pdf_pages_text(bytes(certificate.pdf), tmp_path)).split())
    # the signatory by full name and title (their staff profile), not by role
    assert "Signed by Signatory Tester, Head of Calibration, on" in text
    assert certificate.signatory_role == "Head of Calibration"
    assert "Temperature 20.5 °C; Filter Wratten 12, wedge 4″; Aperture f/5.6" in text
    for absent in ("Magazine", "Shutter", "Light source", "Platen flatness"):
        assert absent not in text
    expected = core.awar([core.Reading(*row.values()) for row in readings],
                         focal_mm=certificate.certified.result["cfl_mm"]["value"], format_side_mm=230.0)
    assert f"AWAR {expected['awar_lpmm']:.0f} lines/mm (area-weighted average over the 230 mm square format" in text
    assert "Radial (lines/mm) 56 50 40 30" in text and "Tangential (lines/mm) 56 45 32 25" in text

    # distortion as laboratories state it: Tables 1 and 1a; Table 1 once, at the field angles (#31, 4)
    document = certificate.certified.result
    assert "Table 1. Radial distortion at the field angles, referred to the CFL (µm)" in text
    assert text.count("Table 1. ") == 1 and "Radial distortion referred to the CFL (µm)" not in text
    assert "Table 1b. Coefficients of the radial distortion" in text
    # along each semi-diagonal (one plate at 0°: bank I measured the semi-diagonal at 135°, between C and B)
    assert "Table 1a. Radial distortion along each semi-diagonal at the field angles (µm)" in text
    along = next(e for e in document["distortion_semi_diagonals"] if e["azimuth_deg"] == 135.0)
    values = " ".join(f"{row['mm']['value'] * 1000:.1f}".replace("-", "−") for row in along["distortion"])
    assert f"135° (C–B) {values}" in text and "135° (C–B) I at 0°" in text
    at_35 = next(row["mm"] for row in document["distortion_at_angles"] if row["beta_deg"] == 35.0)
    angles = " ".join(f"{row['beta_deg']:g}" for row in document["distortion_at_angles"])
    assert f"Field angle β (°) {angles}" in text  # the lab's angles and the calibrator's, ascending
    assert f"{at_35['value'] * 1000:.1f}".replace("-", "−") in text

    def sci(value, places):
        return f"{value:.{places}e}".replace("-", "−")

    k1 = document["coefficients"]["K1"]
    assert f"K1 {sci(k1['value'], 4)} mm⁻² {sci(k1['expanded_uncertainty'], 2)} {sci(-k1['value'], 4)}" in text



def direct_adjustment(inputs: dict) -> dict:
    """The core's calibration adjustment of plate 1A read from the repository's files (not the database),
    with the evaluation's inputs: what the certificate must state."""
    from calibration import reduction as core
    from reports.certification import UNCERTAINTY_INPUTS
    from tests.factories import SEED

    calibrator = core.read_calibrator((SEED / "calibrator.csv").read_bytes(), name="calibrator.csv")
    tables = [core.read_rtable((SEED / name).read_bytes(), calibrator, name=name) for name in ("I-II.csv",
                                                                                               "III-IV.csv")]
    names = ("cfl_criterion", "fit_min_deg", "temperature_c", "asymmetry", "field_angles_deg", "u_fiducial_mm",
             *dict(UNCERTAINTY_INPUTS))
    return core.adjust_calibration(calibrator, [(0.0, tables)], fiducials=[None],
                                   **{name: inputs[name] for name in names}).to_dict()
