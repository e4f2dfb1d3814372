"""How the audit log's entries read on its pages: the event's data as JSON, and its object as a link."""

import json

from django import template
from django.urls import NoReverseMatch, reverse

register = template.Library()

# object_type (app_label.model) -> the page that shows it
OBJECT_PAGES = {
    "calibration.customer": "calibration:customer",
    "calibration.camera": "calibration:camera",
    "calibration.calibrator": "calibration:calibrator",
    "calibration.calibration": "calibration:calibration",
    "calibration.plate": "calibration:plate",
    "calibration.equipment": "calibration:equipment-item",
    "reports.certificate": ("audit:timeline", "certificate"),  # its timeline: every revision, every event
}


@register.filter
def as_json(data) -> str:
    """The event's data as indented JSON (sorted keys), as the CSV export writes it."""
    return json.dumps(data, indent=1, sort_keys=True, ensure_ascii=False, default=str)


@register.filter
def kind_label(event) -> str:
    """The event's kind as a person reads it. Events recorded before their step had a kind of its own (a
    revision opened, recorded as an amendment; a decision on the model check, or a request for one, as a
    review) read as what they were; the stored event is not changed."""
    data, kinds = event.data or {}, type(event).Kind
    if event.kind == kinds.AMENDMENT and data.get("action") == "revision opened":
        return kinds.REVISION_OPENED.label
    if event.kind == kinds.REVIEW and "model_check_decision" in data:  # recorded before it had its kind
        return kinds.MODEL_CHECK_DECIDED.label
    if event.kind == kinds.REVIEW and "model_check_decision_requested" in data:
        return kinds.DECISION_ASKED.label
    return event.get_kind_display()


@register.filter
def object_url(event) -> str:
    """The page of the event's object, when it has one ("" otherwise)."""
    name = OBJECT_PAGES.get(event.object_type)
    if name is None or not str(event.object_id).isdigit():
        return ""
    try:
        if isinstance(name, tuple):
            return reverse(name[0], kwargs={"kind": name[1], "pk": int(event.object_id)})
        return reverse(name, args=[int(event.object_id)])
    except NoReverseMatch:
        return ""
