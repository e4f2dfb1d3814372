"""The certificate PDF: one Django template, one print stylesheet, WeasyPrint.

Nothing is fetched from the network while rendering: the URL fetcher serves
only the project's static files (fonts, stylesheet) and refuses anything else.
"""

import base64
import hashlib
from pathlib import Path

import segno
from django.conf import settings
from django.contrib.staticfiles import finders
from django.core.cache import cache
from django.template.loader import render_to_string
from django.urls import reverse
from weasyprint import HTML
from weasyprint.urls import FatalURLFetchingError, URLFetcher, URLFetcherResponse

from calibration import events, plots
from calibration import reduction as core
from calibration.certification import NotCertifiable, certified_figures_and_key, uncertainty_sources
from calibration.conformity import calibration_conformity
from calibration.selectors import (
    active_rtables,
    calibration_conditions,
    calibration_summary,
    equipment_used,
    model_check_decision,
)
from calibration.templatetags.reduction_format import mm
from reports.selectors import amendment_changes
from reports.typeset import Column, Span, typeset

STATIC_PREFIX = "static:"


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
                        reason="", draft=False, verification_key="") -> dict:
    summary = calibration_summary(calibration)
    plates = []
    for item in summary.plates:
        reduction = item.reduction
        if reduction is None:
            continue
        result = reduction.result
        figures = _print_figures(result)
        plates.append({
            "plate": item.plate,
            "reduction": reduction,
            "result": result,
            "semi_diagonals": core.semi_diagonal_distortion(result),
            "figure3": figures["figure3"],
            "diameters": [
                {"result": d, "figure5": figure5,
                 "table5": table5(d), "table8": table8(d)}
                for d, figure5 in figures["diameters"]
            ],
            "rtables": [(r, bytes(r.content).decode("utf-8-sig", errors="replace") if not
                         bytes(r.content).startswith(b"PK") else None)
                        for r in active_rtables(item.plate)],
        })
    try:
        (certified, key), certified_error = certified_figures_and_key(calibration), ""
    except NotCertifiable as reason:  # only a draft gets here: issuing refuses it first
        (certified, key), certified_error = (None, None), str(reason)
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
        "decision": model_check_decision(calibration, key) if certified and certified["model_check"]["failed"]
        else None,
        "plates": plates,
        "certified": certified,
        "certified_error": certified_error,
        "fiducial_figure": [_data_url(panel) for panel in plots.fiducial_figure(
            certified["fiducials"], certified["coverage_factor"], print_=True)] if certified and certified.get(
            "fiducials") else [],
        "equipment": equipment_used(calibration),
        "budget_sources": [{**row, "value": certified["inputs"].get(row["input"], row["value"])}
                           for row in uncertainty_sources(calibration)] if certified else [],
        "conditions": conditions,
        "conformity": calibration_conformity(calibration, certified, conditions),
        "verification_url": url,
        # the head of the audit chain, an anchor outside the database (calibration.audit)
        "audit_anchor": "" if draft else events.anchor_text(),
        "qr_svg": segno.make(url, error="m").svg_inline(scale=3, border=0) if url else "",
    }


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


def _print_figures(result: dict) -> dict:
    """The print figures of a stored result (drawn once, kept in the shared cache), as images."""
    figures = plots.plate_figures(result, print_=True)
    return {"figure3": _data_url(figures["figure3"]),
            "diameters": [(d, _data_url(svg)) for d, svg in figures["diameters"]]}


def _data_url(svg: str) -> str:
    """A figure as an image of its own: WeasyPrint then styles the page, not each node of every plot."""
    document = svg.replace('class="plot"', 'xmlns="http://www.w3.org/2000/svg"', 1) if "xmlns=" not in svg else svg
    return "data:image/svg+xml;base64," + base64.b64encode(document.encode()).decode()


# WeasyPrint's parsed images, kept between renders in this process: the figures are content-addressed
# data URLs (a stored reduction's figures never change), so a draft's preview and its issue share them.
_IMAGES: dict = {}
MAX_CACHED_IMAGES = 200


def _image_cache() -> dict:
    if len(_IMAGES) > MAX_CACHED_IMAGES:
        _IMAGES.clear()
    return _IMAGES


def render_certificate(*, calibration, number, revision, issued_at, signatory, signatory_role, amends=None,
                       reason="", draft=False, verification_key="") -> bytes:
    return _pdf(certificate_html(
        calibration=calibration, number=number, revision=revision, issued_at=issued_at, signatory=signatory,
        signatory_role=signatory_role, amends=amends, reason=reason, draft=draft, verification_key=verification_key))


# A draft is the same PDF for the same page: its HTML (which holds every figure, table and file it shows, and
# no time of day) is the hash of its inputs. Typesetting it is most of a preview's cost.
DRAFT_TTL_S = 3600


def render_draft(*, calibration, number, revision, issued_at, signatory, amends=None, reason="") -> bytes:
    """The draft certificate, from the shared cache when nothing it shows has changed."""
    html = certificate_html(calibration=calibration, number=number, revision=revision, issued_at=issued_at,
                            signatory=signatory, signatory_role="", amends=amends, reason=reason, draft=True)
    key = "draft:" + hashlib.sha256(html.encode()).hexdigest()
    pdf = cache.get(key)
    if pdf is None:
        pdf = _pdf(html)
        cache.set(key, pdf, DRAFT_TTL_S)
    return pdf


def certificate_html(**context) -> str:
    return render_to_string("reports/certificate.html", certificate_context(**context))


def _pdf(html: str) -> bytes:
    return HTML(string=html, base_url=STATIC_PREFIX, url_fetcher=StaticOnlyFetcher(fail_on_errors=True)).write_pdf(
        cache=_image_cache())
