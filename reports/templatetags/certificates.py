"""The workflow and certificates panel of a calibration's page."""

from django import template

from reports.models import WorkflowEvent
from reports.selectors import calibration_certificates

register = template.Library()


@register.inclusion_tag("reports/_workflow.html", takes_context=True)
def workflow_panel(context, calibration):
    return {
        "calibration": calibration,
        "certificates": list(calibration_certificates(calibration)),
        "events": WorkflowEvent.objects.filter(calibration=calibration).select_related("user"),
        "csrf_token": context.get("csrf_token"),
        "request": context.get("request"),
    }
