"""The certificate PDF: one Django template, one print stylesheet, WeasyPrint.

Nothing is fetched from the network while rendering: the URL fetcher serves
only the project's static files (fonts, stylesheet) and refuses anything else.

An issued certificate is PDF/A-4f (ISO 19005-4: PDF 2.0, archival, with embedded files) and tagged. PDF 2.0
because signing makes it so (pyHanko's associated file is PDF 2.0's /AF, its ECDSA signature ISO 32002's), and
4f because the DCC is attached to it (reports/signing.py). A draft, never kept and with nothing attached, claims
no PDF/A (WeasyPrint has no plain PDF/A-4, and 4f is for files with embedded files). Both carry a structure
tree (headings, paragraphs, the HTML tables with their TH, each figure with its alt text), the document's
language and its title (the HTML's), shown as the window's title. The tables of figures set as lines of text
(reports/typeset.py) are tagged as text, not as tables.
"""

import base64
import functools
import hashlib
from pathlib import Path

import segno
from django.conf import settings
from django.contrib.staticfiles import finders
from django.core.cache import cache
from django.template.loader import render_to_string
from django.urls import reverse
from weasyprint import HTML
from weasyprint.text.fonts import FontConfiguration
from weasyprint.urls import FatalURLFetchingError, URLFetcher, URLFetcherResponse

from calibration import plots
from calibration import reduction as core
from calibration.selectors import (
    active_rtables_received,
    calibration_conditions,
    calibration_summary,
    equipment_used,
    model_check_decision,
    named_readings,
)
from common import events
from common.drawing import DRAWING
from reports import tables
from reports.certification import NotCertifiable, certified_figures_and_key, uncertainty_sources
from reports.conformity import calibration_conformity
from reports.dcc import file_name as dcc_file_name
from reports.readiness import needs_decision
from reports.selectors import amendment_changes
from reports.signing import DCC_FILE_NAME

STATIC_PREFIX = "static:"
ISSUED_VARIANT = "pdf/a-4f"


class ForbiddenFetch(FatalURLFetchingError):
    """The certificate asked for something other than a static file: rendering stops."""


class StaticOnlyFetcher(URLFetcher):
    """WeasyPrint's URL fetcher for certificates: ``static:css/certificate.css`` and nothing else."""

    MIME_TYPES = {"css": "text/css", "ttf": "font/ttf", "svg": "image/svg+xml"}

    def fetch(self, url, headers=None):
        if url.startswith("data:image/svg+xml;base64,"):
            # the certificate's own figures, inlined: nothing leaves the machine
            body = base64.b64decode(url.split(",", 1)[1], validate=True)
            return URLFetcherResponse(url, body, {"Content-Type": "image/svg+xml"})
        if not url.startswith(STATIC_PREFIX):
            raise ForbiddenFetch(f"the certificate may not fetch {url!r}")
        relative = url.removeprefix(STATIC_PREFIX)
        path = None if ".." in Path(relative).parts else finders.find(relative)
        if path is None:
            raise ForbiddenFetch(f"no static file {relative!r}")
        mime = self.MIME_TYPES.get(relative.rsplit(".", 1)[-1], "application/octet-stream")
        return URLFetcherResponse(url, Path(path).read_bytes(), {"Content-Type": mime})


def verification_url(number: str, key: str = "") -> str:
    """The verification page of a certificate; with its key, the page shows what it states."""
    url = settings.SITE_URL.rstrip("/") + reverse("reports:verify", args=[number])
    return f"{url}?key={key}" if key else url


def certificate_context(*, calibration, number, revision, issued_at, signatory, signatory_role, amends=None,
                        reason="", draft=False, verification_key="", dcc_sha256="", dcc_uuid="") -> dict:
    summary = calibration_summary(calibration)
    plates = []
    for item in summary.plates:
        reduction = item.reduction
        if reduction is None:
            continue
        result = reduction.result
        figures = _print_figures(result)
        semi_diagonals = core.semi_diagonal_distortion(result)
        plates.append({
            "plate": item.plate,
            "reduction": reduction,
            "result": result,
            "table3": tables.table3(result),
            "table4": tables.table4(semi_diagonals),
            "semi_diagonals": semi_diagonals,
            "figure3": figures["figure3"],
            "diameters": [
                {"result": d, "figure5": figure5,
                 "table5": tables.table5(d), "table8": tables.table8(d)}
                for d, figure5 in figures["diameters"]
            ],
            "rtables": [(r, bytes(r.content).decode("utf-8-sig", errors="replace") if not
                         bytes(r.content).startswith(b"PK") else None)
                        for r in active_rtables_received(item.plate)],
        })
    try:
        (certified, key), certified_error = certified_figures_and_key(calibration), ""
    except NotCertifiable as why:  # only a draft gets here: issuing refuses it first
        (certified, key), certified_error = (None, None), str(why)
    url = verification_url(number, verification_key) if number else ""
    conditions = calibration_conditions(calibration, certified["cfl_mm"]["value"] if certified else None)
    return {
        "lab_name": settings.LAB_NAME,
        "lab_address": settings.LAB_ADDRESS,
        "calibration": calibration,
        "camera": calibration.camera,
        "customer": calibration.camera.customer,
        "configuration": calibration.configuration,
        "number": number or "DRAFT",
        "revision": revision,
        "amends": amends,
        "reason": reason,
        "changes": amendment_changes(amends, calibration, certified) if amends is not None else None,
        "issued_at": issued_at,
        "signatory": signatory,
        "signatory_role": signatory_role,
        "draft": draft,
        # a demo laboratory's certificates are specimens: its address and fiducial files are illustrative
        "specimen": settings.LAB_DEMO and not draft,
        # the reviewer's decision on a failed model check of the evaluation the certificate states
        "decision": model_check_decision(calibration, key) if certified and needs_decision(certified) else None,
        "named_readings": named_readings(certified) if certified else [],
        "plates": plates,
        "certified": certified,
        "certified_error": certified_error,
        "fiducial_figure": [_data_url(panel) for panel in plots.fiducial_figure(
            certified["fiducials"], certified["coverage_factor"], print_=True)] if certified and certified.get(
            "fiducials") else [],
        "semi_diagonal_figure": _data_url(plots.semi_diagonal_figure(
            certified["distortion_semi_diagonals"], print_=True)) if certified and certified.get(
            "distortion_semi_diagonals") else None,
        "equipment": equipment_used(calibration),
        "budget_sources": _grouped_sources([{**row, "value": certified["inputs"].get(row["input"], row["value"])}
                                            for row in uncertainty_sources(calibration)]) if certified else [],
        "conditions": conditions,
        "tables": _certified_tables(certified, conditions),
        "conformity": calibration_conformity(calibration, certified, conditions),
        "verification_url": url,
        # the head of the audit chain, an anchor outside the database (calibration.audit)
        "audit_anchor": "" if draft else events.anchor_text(),
        # its <title> is the figure's alt text in the PDF's structure tree (not drawn)
        "qr_svg": segno.make(url, error="m").svg_inline(
            scale=3, border=0, title=f"QR code of the verification address {url}") if url else "",
        # the issued DCC, signed before the PDF is typeset: page 1 names it by its file, SHA-256 and UUID
        "dcc": {"sha256": dcc_sha256, "file_name": dcc_file_name(number, revision),
                "attached_as": DCC_FILE_NAME, "uuid": str(dcc_uuid)} if dcc_sha256 else None,
    }


def _certified_tables(c: dict | None, conditions: dict) -> dict:
    """The certificate's tables of figures, each typeset once (reports/tables.py)."""
    out = {}
    if conditions["resolving_power"]:
        out["resolving_power"] = tables.resolving_power(conditions["resolving_power"]["readings"])
    if c is None:
        return out
    out["first_page"] = tables.by_angle(c.get("distortion_at_angles") or c["distortion"], "Radial distortion")
    out["distortion"] = tables.by_angle(c["distortion"], "Distortion")
    if c.get("distortion_at_angles"):
        out["distortion_at_angles"] = tables.by_angle(c["distortion_at_angles"], "Distortion")
    if c.get("asymmetry_at_angles"):
        out["asymmetry"] = tables.by_angle(c["asymmetry_at_angles"], "2θ amplitude")
    if c.get("distortion_semi_diagonals"):
        out["semi_diagonals"] = tables.semi_diagonals(c["distortion_semi_diagonals"])
    if c.get("coefficients"):
        out["coefficients"] = tables.coefficients(c)
        if c["coefficients"].get("correlation"):
            out["correlation"] = tables.correlation(c["coefficients"]["correlation"])
    if c.get("fiducials"):
        out["marks"] = tables.marks(c["fiducials"])
    return out


def _print_figures(result: dict) -> dict:
    """The print figures of a stored result (drawn once, kept in the shared cache), as images."""
    figures = plots.plate_figures(result, print_=True)
    return {"figure3": _data_url(figures["figure3"]),
            "diameters": [(d, _data_url(svg)) for d, svg in figures["diameters"]]}


def _grouped_sources(rows: list[dict]) -> list[dict]:
    """The budget's inputs grouped by where they come from and the evidence they rest on, in their order."""
    groups: dict[tuple, list[dict]] = {}
    for row in rows:
        setting = row["source"].startswith("the laboratory's stated value")
        source = "the laboratory's settings" if setting else row["source"]
        groups.setdefault((source, row["evidence"]), []).append(row)
    return [{"source": source, "evidence": evidence, "rows": found} for (source, evidence), found in groups.items()]


def _data_url(svg: str) -> str:
    """A figure as an image of its own: WeasyPrint then styles the page, not each node of every plot."""
    document = svg.replace('class="plot"', 'xmlns="http://www.w3.org/2000/svg"', 1) if "xmlns=" not in svg else svg
    return "data:image/svg+xml;base64," + base64.b64encode(document.encode()).decode()


# WeasyPrint's parsed images, kept between renders in this process: the figures are content-addressed
# data URLs (a stored reduction's figures never change), so a draft's preview and its issue share them.
_IMAGES: dict = {}
MAX_CACHED_IMAGES = 200


@functools.cache
def _fonts() -> FontConfiguration:
    """The certificate's fonts, loaded into Fontconfig once per process (WeasyPrint keeps one copy of each
    @font-face, keyed by its descriptors), with their shaping caches: about a tenth of a render."""
    return FontConfiguration()


def _image_cache() -> dict:
    if len(_IMAGES) > MAX_CACHED_IMAGES:
        _IMAGES.clear()
    return _IMAGES


def render_certificate(*, calibration, number, revision, issued_at, signatory, signatory_role, amends=None,
                       reason="", draft=False, verification_key="", dcc_sha256="", dcc_uuid="") -> bytes:
    return _pdf(certificate_html(
        calibration=calibration, number=number, revision=revision, issued_at=issued_at, signatory=signatory,
        signatory_role=signatory_role, amends=amends, reason=reason, draft=draft, verification_key=verification_key,
        dcc_sha256=dcc_sha256, dcc_uuid=dcc_uuid), variant=None if draft else ISSUED_VARIANT)


# A draft is the same PDF for the same page: its HTML (which holds every figure, table and file it shows, and
# no time of day) is the hash of its inputs. Typesetting it is most of a preview's cost.
DRAFT_TTL_S = 3600


def render_draft(*, calibration, number, revision, issued_at, signatory, amends=None, reason="") -> bytes:
    """The draft certificate, from the shared cache when nothing it shows has changed."""
    html = draft_html(calibration=calibration, number=number, revision=revision, issued_at=issued_at,
                      signatory=signatory, amends=amends, reason=reason)
    key = draft_key(html)
    pdf = cache.get(key)
    if pdf is None:
        pdf = _pdf(html)
        cache.set(key, pdf, DRAFT_TTL_S)
    return pdf


def draft_html(**context) -> str:
    """A draft certificate's HTML: no signature, no signatory's role, the DRAFT watermark."""
    return certificate_html(**context, signatory_role="", draft=True)


def draft_key(html: str) -> str:
    """The shared cache's key of a draft: the SHA-256 of its HTML."""
    return "draft:" + hashlib.sha256(html.encode()).hexdigest()


def certificate_html(**context) -> str:
    return render_to_string("reports/certificate.html", certificate_context(**context))


def _pdf(html: str, variant: str | None = None) -> bytes:
    """The PDF of a certificate's HTML, tagged; PDF/A when ``variant`` names one (WeasyPrint's name)."""
    with DRAWING:  # WeasyPrint in one thread at a time (common/drawing.py)
        return HTML(string=html, base_url=STATIC_PREFIX,
                    url_fetcher=StaticOnlyFetcher(fail_on_errors=True)).write_pdf(
            cache=_image_cache(), font_config=_fonts(), pdf_variant=variant, pdf_tags=True)
