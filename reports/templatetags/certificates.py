"""The workflow and certificates panel of a calibration's page."""

from django import template

from calibration.models import Calibration, ModelCheckDecision
from calibration.reduction.camera_model import FORMATS, MAX_PIXEL_MM, MIN_PIXEL_MM
from reports import abilities, drafts
from reports.certification import NotCertifiable, certified_figures
from reports.models import WorkflowEvent
from reports.readiness import DECISION_ITEMS, readiness
from reports.selectors import (
    amendment_changes,
    calibration_certificates,
    camera_model_unavailable,
    open_decision_request,
    revised_certificate,
)

register = template.Library()


@register.inclusion_tag("reports/_workflow.html", takes_context=True)
def workflow_panel(context, calibration):
    certificates = list(calibration_certificates(calibration))
    current = next((c for c in certificates if c.is_current), None)
    checklist = readiness(calibration) if calibration.status != Calibration.Status.ISSUED else None
    # ready: its draft typeset ahead for the first preview, and the page says where it stands
    draft = drafts.ahead(calibration) if checklist is not None and checklist.ready else ""
    revised = revised_certificate(calibration) if calibration.revises_id else None
    changes = None
    if revised is not None and calibration.status != Calibration.Status.ISSUED:  # what its reviewer checks
        try:
            document = certified_figures(calibration)
        except NotCertifiable:
            document = None
        changes = amendment_changes(revised, calibration, document)
    return {
        "calibration": calibration,
        "revised": {"certificate": revised} if calibration.revises_id else None,
        "changes": changes, "amends": revised,
        "revisions": calibration.revisions.order_by("created_at"),
        "readiness": checklist,
        "model_check_failed": checklist is not None and any(
            item.key in DECISION_ITEMS for item in checklist.items),
        "decisions": ModelCheckDecision.Decision.choices,
        "certificates": certificates,
        "can": abilities.for_calibration(context["request"].user, calibration, current),
        "events": WorkflowEvent.objects.filter(calibration=calibration).select_related("user"),
        "decision_request": open_decision_request(WorkflowEvent.objects.filter(calibration=calibration)
                                                  .select_related("user").order_by("-created_at", "-id")),
        "decision": _decision(calibration, checklist),
        "residual_summary": _residual_summary(calibration, checklist),
        "draft": draft,
        "csrf_token": context.get("csrf_token"),
        "messages": context.get("messages"),  # the panel's own answers are shown in it (reports.views._back)
        "request": context.get("request"),
    }


def _residual_summary(calibration, checklist, largest: int = 3) -> list[dict]:
    """What the reviewer deciding on a failed model check looks at first: each plate's residual RMS and its
    ``largest`` residuals (bank, nominal angle, residual in mm), from the evaluation the readiness list used."""
    if checklist is None or not any(item.key in DECISION_ITEMS for item in checklist.items):
        return []
    try:
        document = certified_figures(calibration)
    except NotCertifiable:
        return []
    return [{"label": plate.get("label", ""), "rms_mm": plate["residual_rms_mm"],
             "largest": sorted(plate["residuals"], key=lambda r: -abs(r["mm"]))[:largest]}
            for plate in document["plates"]]


def _decision(calibration, checklist):
    """The decision recorded on the current evaluation's failed model check, when the checklist names one."""
    if checklist is None or not any(item.key in ("model_check_decided", "readings_named_kept")
                                    for item in checklist.items):
        return None
    return calibration.model_check_decisions.select_related("decided_by").order_by("-decided_at", "-id").first()


@register.filter
def camera_model_reason(certificate, audience: str = "") -> str:
    """Why a certificate gives no camera model, or "" (reports.selectors.camera_model_unavailable); to a
    customer (``audience`` "customer") in their words."""
    return camera_model_unavailable(certificate, for_customer=audience == "customer")


@register.simple_tag
def camera_model_formats():
    """The camera-model files a certificate gives, as registered (calibration.reduction.camera_model.FORMATS),
    and the pixel sizes their fit takes."""
    return {"formats": list(FORMATS.values()), "min_pixel_mm": f"{MIN_PIXEL_MM:g}", "max_pixel_mm": f"{MAX_PIXEL_MM:g}"}
