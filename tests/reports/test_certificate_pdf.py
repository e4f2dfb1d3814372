"""The issued PDF, read as a person would: its text and its pages as pictures."""

import re
import subprocess

import numpy as np
import pytest
from PIL import Image

from reports import services
from reports.pdf import ForbiddenFetch, StaticOnlyFetcher

from .conftest import PASSWORD, accepted, new_calibration


def pdf_pages_text(pdf: bytes, tmp_path) -> list[str]:
    path = tmp_path / "certificate.pdf"
    path.write_bytes(pdf)
    text = subprocess.run(["pdftotext", "-layout", str(path), "-"], capture_output=True, check=True, text=True)
    return text.stdout.split("\f")[:-1]


def test_pdf_text_has_number_pages_results_signatory_and_uncertainty(issued, tmp_path):
    pages = pdf_pages_text(bytes(issued.pdf), tmp_path)
    assert re.fullmatch(r"CAL-\d{4}-0001", issued.number)
    assert len(pages) >= 4
    for i, page in enumerate(pages, start=1):
        assert f"Certificate {issued.number}" in page, i
        assert f"Page {i} of {len(pages)}" in page, i
    text = "\n".join(pages)
    assert "Report of Calibration" in text
    assert re.search(r"Calibrated focal length \(CFL\)\s+153\.292 mm", text)
    # Table 8 of plate 1A, I-II side I at 45 degrees: columns 1-7 (true minus signs)
    assert re.search(r"I\s+45\s+−0\.829\s+0\.677\s+−0\.151\s+−0\.172\s+0\.020\s+0\.058\s+−0\.114", text)
    flat = " ".join(text.split())  # phrases may wrap across lines
    assert "Signed by Signatory Tester, Signatory" in flat
    assert "Monte Carlo propagation (GUM Supplement 1" in flat and "k = 2" in flat
    assert "Statement of uncertainty" in flat
    assert "NBS multicollimator method with correction for camera tipping" in flat
    assert "balanced criterion" in flat
    assert "Calibration report MC-2025-17" in flat  # traceability
    assert "shall not be reproduced except in full" in flat
    assert f"/verify/{issued.number}/" in flat
    assert f"End of certificate {issued.number}" in pages[-1]
    assert "bank,beta_deg,r_mm" in text and "II,45,153.690" in text  # the raw r-tables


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


def test_a_two_plate_certificate_gives_each_plate_and_the_mean(lab_setup, seed_dir, people, tmp_path):
    calibration = new_calibration(lab_setup, seed_dir, people["tech"], plates=("1A", "2B"))
    certificate = services.certificate_issue(calibration=accepted(calibration, people), user=people["signatory"],
                                             password=PASSWORD)
    text = " ".join("\n".join(pdf_pages_text(bytes(certificate.pdf), tmp_path)).split())
    assert "Values are the mean of 2 plates" in text
    assert "Plate 1A (orientation 0°)" in text and "Plate 2B (orientation 180°)" in text
    assert "scatter between plates" in text


def test_draft_preview_is_watermarked_and_not_stored(client, calibration, people, tmp_path):
    client.force_login(people["tech"])
    response = client.get(f"/calibrations/{calibration.pk}/preview.pdf")
    assert response.status_code == 200 and response["Content-Type"] == "application/pdf"
    text = "\n".join(pdf_pages_text(response.content, tmp_path))
    assert "DRAFT" in text and "not signed" in text
    assert calibration.certificates.count() == 0


def test_the_renderer_fetches_only_static_files():
    fetcher = StaticOnlyFetcher(fail_on_errors=True)
    assert fetcher.fetch("static:css/certificate.css").content_type == "text/css"
    for url in ("https://example.org/font.ttf", "file:///etc/passwd", "static:../config/settings/base.py",
                "static:nope.css"):
        with pytest.raises(ForbiddenFetch):
            fetcher.fetch(url)
