"""The auditor's pages: the event log (searchable, exportable) and record timelines with readable diffs."""

import csv
import datetime
import json
import re

from django.core.exceptions import FieldDoesNotExist
from django.core.paginator import Paginator
from django.db import models
from django.http import Http404, HttpResponse
from django.shortcuts import get_object_or_404, render
from django.utils.dateparse import parse_date

from accounts.abilities import action_required
from audit import log as audit_log
from audit.models import AuditEvent
from audit.selectors import named
from calibration.models import Calibration, Camera, Specification
from reports.models import Certificate

PAGE_SIZE = 50
# A spreadsheet would run these as formulas; a leading apostrophe keeps them text.
FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")


def _events(params):
    events = AuditEvent.objects.order_by("-id")
    if params.get("user"):
        events = events.filter(username__iexact=params["user"].strip())
    if params.get("kind"):
        events = events.filter(kind=params["kind"])
    if params.get("object_type"):
        events = events.filter(object_type=params["object_type"].strip())
    if params.get("object_id"):
        events = events.filter(object_id=params["object_id"].strip())
    start, end = parse_date(params.get("from", "") or ""), parse_date(params.get("to", "") or "")
    if start:
        events = events.filter(created_at__date__gte=start)
    if end:
        events = events.filter(created_at__date__lte=end)
    return events


def _filters(request) -> dict:
    """The event filters of a request: user, kind, object and a date range (bad dates ignored)."""
    params = {key: request.GET.get(key, "") for key in ("user", "kind", "object_type", "object_id")}
    params["from"], params["to"] = _safe_date(request.GET.get("from", "")), _safe_date(request.GET.get("to", ""))
    return params


def _safe_date(text: str) -> str:
    try:
        return text if parse_date(text or "") else ""
    except ValueError:
        return ""


@action_required("audit")
def event_list(request):
    params = _filters(request)
    page = Paginator(_events(params), PAGE_SIZE).get_page(request.GET.get("page"))
    page.object_list = named(page.object_list)
    return render(request, "audit/events.html",
                  {"page": page, "params": params, "kinds": AuditEvent.Kind.choices})


# Inside a cell, a formula after a separator: a spreadsheet that splits on ';' (or ',' or a tab) would run it
# as its own cell ("x;=cmd|..."). A sign before a digit is a number, not a formula.
INNER_FORMULA = re.compile(r"([;,\t\r\n]\s*)(=|@|[+-](?![\d.\s]))")


def neutralised(value) -> str:
    text = "" if value is None else str(value)
    text = INNER_FORMULA.sub(r"\1'\2", text)
    return "'" + text if text.startswith(FORMULA_STARTS) else text


@action_required("audit")
def event_csv(request):
    params = _filters(request)
    response = HttpResponse(content_type="text/csv; charset=utf-8")
    response["Content-Disposition"] = 'attachment; filename="audit-events.csv"'
    writer = csv.writer(response)
    writer.writerow(["id", "created_at_utc", "kind", "user", "object_type", "object_id", "data", "hash",
                     "previous_hash"])
    for event in _events(params).iterator():
        writer.writerow([neutralised(v) for v in (
            event.id, event.created_at.isoformat(), event.kind, event.username, event.object_type, event.object_id,
            json.dumps(event.data, sort_keys=True, ensure_ascii=False, default=str), event.hash,
            event.previous_hash)])
    return response


def _readable(model, field: str, value):
    """A field's value as its page shows it: a choice by its label ("Submitted for review"), a related record
    by its name ("Demo stereo comparator s/n DEMO-CMP-1"), not its code or id."""
    try:
        found = model._meta.get_field(field)
    except FieldDoesNotExist:
        return value
    if isinstance(found, models.ForeignKey) and value is not None:
        related = found.related_model._default_manager.filter(pk=value).first()
        return value if related is None else str(related)
    if isinstance(value, datetime.datetime):  # to the second, in UTC, as every time of the log
        return value.astimezone(datetime.UTC).strftime("%Y-%m-%d %H:%M:%S UTC")
    choices = found.flatchoices
    return dict(choices).get(value, value) if choices else value


def _history_entries(record_label, history):
    """Each change of one record: who, when, what kind, and the fields before and after."""
    entries, previous = [], None
    for item in history.order_by("history_date", "history_id"):
        changes = []
        if previous is not None:
            model = type(item.instance)
            changes = [(c.field, _readable(model, c.field, c.old), _readable(model, c.field, c.new))
                       for c in item.diff_against(previous).changes]
        entries.append({"when": item.history_date, "who": item.history_user, "record": record_label,
                        "type": {"+": "created", "~": "changed", "-": "deleted"}[item.history_type],
                        "changes": changes})
        previous = item
    return entries


def _calibration_records(calibration):
    """The calibration's records with their histories, and the objects whose audit events belong to its
    timeline: the calibration, its plates, r-tables, fiducial files, reductions and certificates."""
    records = [(str(calibration), calibration.history.all())]
    objects = [calibration]
    for plate in calibration.plates.all():
        records.append((f"Plate {plate.label}", plate.history.all()))
        objects.append(plate)
        for rtable in plate.rtables.all():
            records.append((f"R-table {rtable.file_name} (plate {plate.label})", rtable.history.all()))
            objects.append(rtable)
        for fiducials in plate.fiducial_files.all():
            records.append((f"Fiducial file {fiducials.file_name} (plate {plate.label})", fiducials.history.all()))
            objects.append(fiducials)
        for reduction in plate.reductions.all():
            records.append((f"Reduction {reduction.pk} (plate {plate.label})", reduction.history.all()))
            objects.append(reduction)
    for certificate in calibration.certificates.all():
        records.append((str(certificate), certificate.history.all()))
        objects.append(certificate)
    # its evaluations, the reviewers' decisions and the customer's specification: their seals and changes are
    # events of its timeline too
    objects += [*calibration.certified_evaluations.all(), *calibration.model_check_decisions.all()]
    specification = Specification.objects.filter(calibration=calibration).first()
    if specification is not None:
        records.append((str(specification), specification.history.all()))
        objects.append(specification)
    return records, [(audit_log.object_type(type(obj)), obj.pk) for obj in objects]


@action_required("audit")
def timeline(request, kind: str, pk: int):
    if kind == "camera":
        camera = get_object_or_404(Camera, pk=pk)
        subject, records = str(camera), [(str(camera), camera.history.all())]
        objects = [("calibration.camera", camera.pk)]
        for calibration in camera.calibrations.all():
            more_records, more_objects = _calibration_records(calibration)
            records, objects = records + more_records, objects + more_objects
    elif kind == "certificate":  # every revision, with its calibration's records and events (#31, 8)
        certificate = get_object_or_404(Certificate, pk=pk)
        revisions = Certificate.objects.filter(number=certificate.number).order_by("revision")
        subject = f"certificate {certificate.number}"
        records, objects, seen = [], [], set()
        for revision in revisions:
            if revision.calibration_id in seen:  # an administrative amendment: its calibration's already in
                continue
            seen.add(revision.calibration_id)
            more_records, more_objects = _calibration_records(revision.calibration)
            records, objects = records + more_records, objects + more_objects
    elif kind == "calibration":
        calibration = get_object_or_404(Calibration, pk=pk)
        subject = str(calibration)
        records, objects = _calibration_records(calibration)
    else:
        raise Http404("No such timeline")
    entries = [entry for label, history in records for entry in _history_entries(label, history)]
    entries.sort(key=lambda entry: entry["when"])
    events = AuditEvent.objects.none()
    for object_type, object_id in objects:
        events |= AuditEvent.objects.filter(object_type=object_type, object_id=str(object_id))
    return render(request, "audit/timeline.html",
                  {"subject": subject, "entries": entries, "events": named(events.order_by("id"))})
