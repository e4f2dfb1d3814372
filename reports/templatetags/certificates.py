"""The workflow and certificates panel of a calibration's page."""

from django import template

from calibration.certification import NotCertifiable, certified_figures
from calibration.models import Calibration, ModelCheckDecision
from calibration.readiness import readiness
from reports import abilities
from reports.models import WorkflowEvent
from reports.selectors import (
    amendment_changes,
    calibration_certificates,
    camera_model_unavailable,
    revised_certificate,
)

register = template.Library()


@register.inclusion_tag("reports/_workflow.html", takes_context=True)
def workflow_panel(context, calibration):
    certificates = list(calibration_certificates(calibration))
    current = next((c for c in certificates if c.is_current), None)
    checklist = readiness(calibration) if calibration.status != Calibration.Status.ISSUED else None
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
            item.key in ("model_check_failed", "model_check_decided") for item in checklist.items),
        "decisions": ModelCheckDecision.Decision.choices,
        "certificates": certificates,
        "can": abilities.for_calibration(context["request"].user, calibration, current),
        "events": WorkflowEvent.objects.filter(calibration=calibration).select_related("user"),
        "csrf_token": context.get("csrf_token"),
        "messages": context.get("messages"),  # the panel's own answers are shown in it (reports.views._back)
        "request": context.get("request"),
    }


@register.filter
def camera_model_reason(certificate) -> str:
    """Why a certificate gives no camera model, or "" (reports.selectors.camera_model_unavailable)."""
    return camera_model_unavailable(certificate)
