"""Pages for the laboratory's staff. Thin: a form, a service or selector, a template."""

from django.contrib import messages
from django.contrib.auth.models import User
from django.core.exceptions import ObjectDoesNotExist, ValidationError
from django.core.paginator import Paginator
from django.db.models import Q
from django.http import Http404, HttpResponse
from django.shortcuts import get_object_or_404, redirect, render
from django.urls import reverse
from django.utils import timezone
from django.utils.http import content_disposition_header
from django.views.decorators.http import require_POST

from accounts import services as account_services
from accounts.abilities import action_required
from accounts.invitations import NotMailed, mailer
from accounts.models import Authorisation
from accounts.permissions import staff_required
from accounts.roles import STAFF_ROLES
from calibration import certificates, plots, selectors, services
from calibration import reduction as core
from calibration.certificates import NotCertifiable, certified_figures, uncertainty_inputs
from calibration.forms import (
    AuthorisationForm,
    CalibrationForm,
    CalibratorConfigurationForm,
    CalibratorForm,
    CameraForm,
    CustomerForm,
    EquipmentCertificateForm,
    EquipmentForm,
    PlateForm,
    ReductionParametersForm,
    RTableUploadForm,
    SpecificationForm,
    StaffInviteForm,
)
from calibration.models import Calibration, Camera, Customer, FiducialFile, Plate, RTable, Specification
from calibration.reduction.adjustment.stated import CONFIGURATION, stated_by
from calibration.selectors import named_readings, swapped
from common import once, storage
from equipment.models import Calibrator, CalibratorConfiguration, Equipment, EquipmentCertificate

PAGE_SIZE = 25
# The plate page has two forms with the reduction parameters: the "reduce again" one has ids of its own.
REDUCE_IDS = "id_reduce_%s"


def _page(request, queryset):
    return Paginator(queryset, PAGE_SIZE).get_page(request.GET.get("page"))


def _list_context(request, queryset, **extra):
    return {
        "page": _page(request, queryset),
        "search": request.GET.get("q", ""),
        "sort": request.GET.get("sort", ""),
        **extra,
    }


def _found(select, pk: int, noun: str):
    """``select(pk)``, or a 404 that names what is missing."""
    try:
        return select(pk)
    except ObjectDoesNotExist:
        raise Http404(f"No such {noun}") from None


def _uploaded(file) -> services.UploadedFile:
    return services.UploadedFile.received(file)


def _certificate_file(file) -> services.UploadedFile:
    return services.UploadedFile.received(file, services.MAX_EQUIPMENT_CERTIFICATE_BYTES)


def _edit(request, model, form_class, pk, noun, message, initial=None):
    """The new/edit page of a simple record: one model form, saved in one transaction."""
    obj = get_object_or_404(model, pk=pk) if pk else None
    data = request.POST if request.method == "POST" else None
    form = form_class(data, instance=obj, initial=None if obj else initial)
    return _save_form(request, form, "calibration/form.html",
                      {"title": f"{'Edit' if obj else 'New'} {noun}", "back": obj,
                       "cancel": obj.get_absolute_url() if obj else reverse(f"calibration:{noun}s")}, message)


def add_errors(form, invalid: ValidationError) -> None:
    """A service's refusal onto the form: each message at its field, the rest above the form."""
    for field, errors in invalid.message_dict.items():
        form.add_error(field if field in form.fields else None, errors)


def _save_form(request, form, template, context, message, create=None):
    """Validate a model form (the model's own rules) and hand its clean data to the record services;
    redirect to the object. ``create(fields)`` makes a new record (default: ``services.record_create``)."""
    if request.method == "POST" and form.is_valid():
        fields = {name: form.cleaned_data[name] for name in form._meta.fields}
        try:
            if form.instance.pk:
                obj = services.record_update(obj=form.instance, fields=fields, user=request.user)
            elif create is not None:
                obj = create(fields)
            else:
                obj = services.record_create(model=form._meta.model, fields=fields, user=request.user)
        except (services.RecordRefused, services.CalibrationFrozen) as refused:
            form.add_error(None, str(refused))
        except ValidationError as invalid:  # a rule that needs the database as it is now
            form.add_error(None, invalid)
        else:
            if form.instance.pk and not form.has_changed():
                messages.info(request, f"Nothing changed: {obj} is as it was.")
            else:
                messages.success(request, message.format(obj=obj))
            return redirect(obj)
    status = 400 if request.method == "POST" else 200
    return render(request, template, {**context, "form": form}, status=status)


# --- dashboard --------------------------------------------------------------


# --- customers --------------------------------------------------------------


def _searchable_list(request, selector, template: str, default_sort: str):
    """A list page with ``?q=`` search and ``?sort=`` through its selector, paginated."""
    queryset = selector(search=request.GET.get("q", ""), sort=request.GET.get("sort", default_sort))
    return render(request, template, _list_context(request, queryset))


@staff_required
def customer_list(request):
    return _searchable_list(request, selectors.customers_list, "calibration/customer_list.html", "name")


@staff_required
def customer_detail(request, pk: int):
    customer = get_object_or_404(Customer, pk=pk)
    cameras = selectors.cameras_list(customer=customer)
    return render(request, "calibration/customer_detail.html", {"customer": customer, "cameras": cameras})


@action_required("record")
def customer_form(request, pk: int | None = None):
    return _edit(request, Customer, CustomerForm, pk, "customer", "Saved customer {obj}.")


# --- cameras ----------------------------------------------------------------


@staff_required
def camera_list(request):
    return _searchable_list(request, selectors.cameras_list, "calibration/camera_list.html", "make")


@staff_required
def camera_detail(request, pk: int):
    camera = get_object_or_404(Camera.objects.select_related("customer"), pk=pk)
    history = selectors.camera_history(camera)
    points = selectors.certified_cfl_points(history)
    return render(request, "calibration/camera_detail.html", {
        "camera": camera,
        "history": history,
        "trend_svg": plots.cfl_trend_svg(points) if len(points) >= 2 else None,
    })


@action_required("record")
def camera_form(request, pk: int | None = None):
    return _edit(request, Camera, CameraForm, pk, "camera", "Saved camera {obj}.",
                 initial={"customer": request.GET.get("customer")})


# --- calibrators ------------------------------------------------------------


@staff_required
def calibrator_list(request):
    return render(request, "calibration/calibrator_list.html",
                  _list_context(request, selectors.calibrators_list()))


@staff_required
def calibrator_detail(request, pk: int):
    calibrator = get_object_or_404(Calibrator, pk=pk)
    return render(request, "calibration/calibrator_detail.html",
                  _calibrator_context(calibrator, CalibratorConfigurationForm()))


def _calibrator_context(calibrator, form, errors=()):
    configurations = list(selectors.calibrator_configurations(calibrator))
    current = configurations[0] if configurations else None
    return {"calibrator": calibrator, "configurations": configurations, "current": current,
            "current_uncertainties": _stated(uncertainty_inputs(current)) if current else None,
            "form": form, "upload_errors": errors}


def _stated(values: dict) -> list[tuple]:
    """(label, value, unit) of each input a configuration states (calibration.reduction's INPUTS), in order."""
    return [(spec.label, values[spec.name], spec.unit) for spec in stated_by(CONFIGURATION)]


@action_required("calibrator")
def calibrator_form(request, pk: int | None = None):
    return _edit(request, Calibrator, CalibratorForm, pk, "calibrator",
                 "Saved calibrator {obj}. Upload its calibrator file to add a configuration.")


@action_required("calibrator")
@require_POST
def calibrator_configuration_create(request, pk: int):
    calibrator = get_object_or_404(Calibrator, pk=pk)
    form = CalibratorConfigurationForm(request.POST, request.FILES)
    errors = []
    if form.is_valid():
        try:
            services.calibrator_configuration_create(
                calibrator=calibrator, file=_uploaded(form.cleaned_data["file"]), user=request.user,
                traceability=form.cleaned_data["traceability"], calibrated_on=form.cleaned_data["calibrated_on"],
                calibration_due=form.cleaned_data["calibration_due"],
                uncertainties={name: form.cleaned_data[name] for name in form.UNCERTAINTIES},
                certificate={"issuer": form.cleaned_data["certificate_issuer"],
                             "number": form.cleaned_data["certificate_number"],
                             **({"file": _certificate_file(form.cleaned_data["certificate_file"])}
                                if form.cleaned_data["certificate_file"] else {})},
            )
        except services.UploadRejected as rejected:
            errors = rejected.errors
        else:
            messages.success(request, "Added a configuration from the calibrator file.")
            return redirect(calibrator)
    return render(request, "calibration/calibrator_detail.html", _calibrator_context(calibrator, form, errors),
                  status=400)


# --- equipment: comparators and thermometers ---------------------------------


@staff_required
def equipment_list(request):
    return render(request, "calibration/equipment_list.html", {
        "equipment": selectors.equipment_with_certificates(), "today": timezone.localdate()})


@action_required("calibrator")
def equipment_form(request, pk: int | None = None):
    item = get_object_or_404(Equipment, pk=pk) if pk else None
    form = EquipmentForm(request.POST if request.method == "POST" else None, instance=item)
    return _save_form(request, form, "calibration/form.html",
                      {"title": f"{'Edit' if item else 'New'} equipment", "back": item,
                       "cancel": item.get_absolute_url() if item else reverse("calibration:equipment")},
                      "Saved the {obj}. Record its calibration certificate below.")


@staff_required
def equipment_detail(request, pk: int):
    item = get_object_or_404(Equipment, pk=pk)
    return render(request, "calibration/equipment_detail.html", _equipment_context(
        item, EquipmentCertificateForm(equipment=item)))


def _equipment_context(item, form):
    return {"item": item, "certificates": list(item.certificates.select_related("created_by")),
            "in_force": selectors.certificate_in_force(item, timezone.localdate()), "form": form,
            "today": timezone.localdate()}


@action_required("calibrator")
@require_POST
def equipment_certificate_create(request, pk: int):
    item = get_object_or_404(Equipment, pk=pk)
    form = EquipmentCertificateForm(request.POST, request.FILES, equipment=item)
    if form.is_valid():
        try:
            services.equipment_certificate_create(
                equipment=item, file=_certificate_file(form.cleaned_data["file"]), user=request.user,
                fields={name: form.cleaned_data[name] for name in form._meta.fields if name in form.fields})
        except ValidationError as invalid:
            add_errors(form, invalid)
        else:
            messages.success(request, f"Recorded the calibration certificate of {item}.")
            return redirect(item)
    return render(request, "calibration/equipment_detail.html", _equipment_context(item, form), status=400)


@staff_required
def configuration_certificate_file(request, pk: int, configuration_pk: int):
    """A calibrator configuration's own calibration certificate, exactly as received (checked by its SHA-256)."""
    record = get_object_or_404(CalibratorConfiguration, pk=configuration_pk, calibrator_id=pk)
    if not record.certificate_stored_as:
        raise Http404("No certificate file recorded")
    content = storage.read(record.certificate_stored_as, record.certificate_sha256)
    return file_download(content, record.certificate_file_name, record.certificate_sha256,
                         extension=services.certificate_file_type(content) or "bin")


@staff_required
def equipment_certificate_file(request, pk: int, certificate_pk: int):
    """An equipment certificate's file, exactly as received (its bytes checked against its SHA-256)."""
    record = get_object_or_404(EquipmentCertificate, pk=certificate_pk, equipment_id=pk)
    content = bytes(record.content)
    return file_download(content, record.file_name, record.sha256,
                         extension=services.certificate_file_type(content) or "bin")


# --- calibrations and plates -------------------------------------------------


@staff_required
def calibration_list(request):
    queryset = selectors.calibrations_list(
        search=request.GET.get("q", ""), status=request.GET.get("status", ""),
        sort=request.GET.get("sort", "-created"),
    )
    return render(request, "calibration/calibration_list.html",
                  _list_context(request, queryset, statuses=Calibration.Status.choices,
                                status=request.GET.get("status", "")))


@staff_required
def calibration_detail(request, pk: int):
    calibration = _found(selectors.calibration_detail, pk, "calibration")
    context = _calibration_context(request, calibration, PlateForm())
    return render(request, "calibration/calibration_detail.html", context)


def _calibration_context(request, calibration, plate_form) -> dict:
    """The calibration page: its plates and its certified figures, or why there are none yet."""
    try:
        certified, certified_error = certified_figures(calibration), ""
    except NotCertifiable as reason:
        certified, certified_error = None, str(reason)
    fiducials = certified and certified.get("fiducials")
    conditions = selectors.calibration_conditions(calibration, certified["cfl_mm"]["value"] if certified else None)
    return {"calibration": calibration, "summary": selectors.calibration_summary(calibration),
            "can": {"change": services.change_calibration(request.user, calibration)},
            "plate_form": plate_form, "certified": certified, "certified_error": certified_error,
            "fiducial_svg": plots.fiducial_figure(fiducials, certified["coverage_factor"]) if fiducials else "",
            "conditions": conditions, "conformity": certificates.conformity(calibration, certified, conditions),
            "panel_messages": True}  # the review and sign panel shows its own answers (reports.views._back)


@action_required("calibration")
def specification_form(request, pk: int):
    """The customer's specification of a calibration: its limits and the decision rule agreed."""
    calibration = get_object_or_404(Calibration, pk=pk)
    if not calibration.is_editable:
        messages.error(request, f"Calibration #{calibration.pk} is {calibration.get_status_display().lower()}; "
                                "its specification can no longer change.")
        return redirect(calibration)
    existing = Specification.objects.filter(calibration=calibration).first()
    form = SpecificationForm(request.POST if request.method == "POST" else None, instance=existing)
    form.instance.calibration = calibration
    return _save_form(request, form, "calibration/form.html",
                      {"title": "Customer's specification", "back": calibration,
                       "cancel": calibration.get_absolute_url()},
                      "Saved the customer's specification.", create=lambda fields: services.specification_record(
                          calibration=calibration, fields=fields, user=request.user))


@action_required("calibration")
def calibration_form(request, pk: int | None = None):
    calibration = get_object_or_404(Calibration, pk=pk) if pk else None
    if calibration is not None and not calibration.is_editable:
        messages.error(request, f"Calibration #{calibration.pk} is {calibration.get_status_display().lower()}; "
                                "it can no longer be edited.")
        return redirect(calibration)
    initial = {"camera": request.GET.get("camera")} if not calibration else None
    form = CalibrationForm(request.POST if request.method == "POST" else None, instance=calibration, initial=initial)
    if calibration is None:
        form.instance.technician = request.user  # the model's rules see who measures
    return _save_form(request, form, "calibration/form.html",
                      {"title": "Edit calibration" if calibration else "New calibration", "back": calibration,
                       "cancel": (calibration.get_absolute_url() if calibration
                                  else reverse("calibration:calibrations"))},
                      "Saved {obj}.", create=lambda fields: services.calibration_create(
                          fields=fields, technician=request.user, user=request.user))


@action_required("calibration")
@require_POST
def plate_create(request, pk: int):
    calibration = get_object_or_404(Calibration, pk=pk)
    form = PlateForm(request.POST, calibration=calibration)
    if form.is_valid():
        try:
            plate = services.plate_create(calibration=calibration, user=request.user, **form.cleaned_data)
        except services.CalibrationFrozen as frozen:
            messages.error(request, str(frozen))
            return redirect(calibration)
        messages.success(request, f"Added plate {plate.label}. Upload its r-tables.")
        return redirect(plate)
    return render(request, "calibration/calibration_detail.html", _calibration_context(request, calibration, form),
                  status=400)


def _plate_context(plate, reduction_id=None):
    reductions = list(selectors.plate_reductions(plate))
    chosen = None
    if reductions:
        chosen = next((r for r in reductions if str(r.pk) == str(reduction_id)), None) if reduction_id else None
        if reduction_id and chosen is None:
            raise Http404("No such reduction of this plate")
        chosen = chosen or reductions[0]
        chosen = plate.reductions.get(pk=chosen.pk)  # with its result document
    result = chosen.result if chosen else None
    figures = plots.plate_figures(result) if result else {"figure3": None, "diameters": []}
    return {
        "plate": plate,
        "reduction": chosen,
        "is_latest": bool(chosen and chosen.pk == reductions[0].pk),
        "reductions": reductions,
        "result": result,
        "figure3_svg": figures["figure3"],
        "diameters": figures["diameters"],
        "rtables": selectors.active_rtables(plate),
        "rtable_history": selectors.plate_rtables_history(plate),
        "fiducials": selectors.plate_fiducials(plate),
        "fiducial_history": selectors.plate_fiducials_history(plate),
        "named_readings": _named_readings(plate),
        "findings": plate_findings(plate, result if chosen and chosen.pk == reductions[0].pk else None),
    }


def _named_readings(plate) -> list[str]:
    """The readings of this plate that the calibration's blunder test names (none when it cannot be adjusted)."""
    try:
        return named_readings(certified_figures(plate.calibration), plate.label)
    except NotCertifiable:
        return []


@staff_required
def plate_detail(request, pk: int):
    plate = _found(selectors.plate_detail, pk, "plate")
    return _plate_page(request, plate, reduction_id=request.GET.get("reduction"))


def _plate_page(request, plate, *, reduction_id=None, status=200, **shown):
    """The plate page; ``shown`` replaces its forms or adds errors after a refused POST."""
    context = _plate_context(plate, reduction_id)
    initial = {"fit_min_deg": core.DEFAULT_FIT_MIN_DEG, "cfl_criterion": core.DEFAULT_CFL_CRITERION}
    if context["reduction"]:
        initial = {"fit_min_deg": context["reduction"].fit_min_deg,
                   "cfl_criterion": context["reduction"].cfl_criterion}
    return render(request, "calibration/plate_detail.html", {
        **context,
        "can": {"change": services.change_calibration(request.user, plate.calibration)},
        "upload_form": RTableUploadForm(initial=initial),
        "reduce_form": ReductionParametersForm(initial=initial, auto_id=REDUCE_IDS),
        **shown,
    }, status=status)


@staff_required
def received_file(request, pk: int, kind: str, file_pk: int):
    """An r-table or fiducial file of a plate, exactly as received (its bytes checked against its SHA-256)."""
    model = {"rtable": RTable, "fiducials": FiducialFile}.get(kind)
    if model is None:
        raise Http404("No such kind of file")
    record = get_object_or_404(model, pk=file_pk, plate_id=pk)
    content = bytes(record.content)
    return file_download(content, record.file_name, record.sha256, extension=core.tabular_format(content))


def file_download(content: bytes, name: str, sha256: str, *, extension: str = "") -> HttpResponse:
    """A file as received, as an attachment under a cleaned name (ending in ``extension``, the format it was
    read as, when given), with its SHA-256 in a header."""
    response = HttpResponse(content, content_type="application/octet-stream")
    response["Content-Disposition"] = content_disposition_header(True, download_name(name, extension))
    response["X-Content-SHA256"] = sha256
    return response


def download_name(name: str, extension: str = "") -> str:
    """An uploaded file's name as a download names it: its last path part, with every character that could
    end or extend the header (quotes, semicolons, backslashes, controls) replaced, so that a name such as
    'I-II.csv"; filename*=UTF-8''evil.hta' downloads as one harmless name; with ``extension``, the name's own
    is replaced by it, so that a table read as CSV never downloads as something a computer would run."""
    base = name.replace("\\", "/").rsplit("/", 1)[-1]
    cleaned = "".join(c if (c.isalnum() or c in "._- ()") else "_" for c in base).strip(" .") or "file"
    if extension:
        stem = cleaned.rsplit(".", 1)[0] if "." in cleaned else cleaned
        return f"{stem[:190]}.{extension}"
    return cleaned[:200]


@action_required("calibration")
@require_POST
def plate_upload(request, pk: int):
    def upload(plate, data) -> str:
        files = [_uploaded(f) for f in data["files"]]
        reduction = services.rtables_upload(plate=plate, files=files, user=request.user,
                                            fit_min_deg=data["fit_min_deg"], cfl_criterion=data["cfl_criterion"])
        fiducials = sum(core.is_fiducial_file(file.content) for file in files)
        stored = [_count(len(files) - fiducials, "r-table"), "the fiducial file" if fiducials else ""]
        message = f"Stored {' and '.join(part for part in stored if part)}"
        if reduction is not None:
            message = f"{message} and reduced the plate."
        elif len(files) > fiducials:
            message = f"{message}. The plate is reduced once every diameter has an r-table."
        else:
            message = f"{message}; the certified figures now place the PPA in the fiducial frame."
        findings = plate_findings(plate, reduction.result if reduction is not None else None)
        if findings:  # stored as received, but not what it should be: said first, in amber
            return Checked(f"{message} Check before going on: {'; '.join(findings)}.")
        return message

    if refused := once.refusal(request):
        (messages.error if refused == once.NO_TOKEN else messages.info)(request, refused)
        return redirect("calibration:plate", pk=pk)
    return _plate_action(request, pk, RTableUploadForm(request.POST, request.FILES), upload, "upload")


@action_required("calibration")
@require_POST
def plate_reduce(request, pk: int):
    def reduce(plate, data) -> str:
        services.plate_reduce(plate=plate, user=request.user, **data)
        return "Reduced the plate again; the earlier reductions are kept."

    return _plate_action(request, pk, ReductionParametersForm(request.POST, auto_id=REDUCE_IDS), reduce, "reduce")


class Checked(str):
    """The message of a plate action that succeeded with findings: shown as a warning, not a success."""


def plate_findings(plate, result: dict | None) -> list[str]:
    """What a person should check on a plate before going on: rows whose banks look swapped (in ``result``,
    its latest reduction) and files that are, byte for byte, another file of the calibration."""
    found = [swapped(d) for d in (result or {}).get("diameters", []) if swapped(d)]
    return found + selectors.repeated_files(plate)


def _count(n: int, noun: str) -> str:
    return "" if n == 0 else f"{n} {noun}{'' if n == 1 else 's'}"


def _plate_action(request, pk: int, form, act, name: str):
    """A plate's form posted: ``act(plate, clean data)`` returns the success message; a refusal
    shows the plate page with the form's errors (``name``: upload or reduce)."""
    plate = get_object_or_404(Plate.objects.select_related("calibration__configuration"), pk=pk)
    errors = []
    if form.is_valid():
        try:
            message = act(plate, form.cleaned_data)
        except services.UploadRejected as rejected:
            errors = rejected.errors
        except services.CalibrationFrozen as frozen:
            once.release(request)
            messages.error(request, str(frozen))
            return redirect(plate)
        except services.NothingChanged as unchanged:
            messages.info(request, str(unchanged))
            return redirect(plate)
        else:
            (messages.warning if isinstance(message, Checked) else messages.success)(request, message)
            return redirect(plate)
    once.release(request)  # refused: nothing was stored, the same form may be sent again
    return _plate_page(request, selectors.plate_detail(pk), status=400, **{f"{name}_form": form,
                                                                            f"{name}_errors": errors})


# --- staff accounts (the lab administrator) ---------------------------------


def _staff_accounts():
    return (User.objects.filter(Q(groups__name__in=STAFF_ROLES) | Q(is_active=False)).distinct()
            .exclude(membership__isnull=False).exclude(is_superuser=True).order_by("username"))


def _staff_page(request, invite_form, status=200, authorisation_form=None):
    accounts = _staff_accounts().prefetch_related("groups").select_related("staff_profile")
    rows = [(account, {g.name for g in account.groups.all()}) for account in accounts]
    today = timezone.localdate()
    shown = Authorisation.objects.filter(user__in=[account for account, _ in rows])
    in_force = set(shown.in_force(today).values_list("pk", flat=True))
    authorisations = [(record, record.pk in in_force,
                       account_services.confirmation_refused(record, request.user)
                       if record.awaiting_confirmation else "")
                      for record in shown.select_related("user", "granted_by", "revoked_by", "confirmed_by")]
    return render(request, "calibration/staff.html", {
        "rows": rows, "roles": STAFF_ROLES, "form": invite_form, "authorisations": authorisations,
        "pending_count": sum(1 for record, _, _ in authorisations
                             if record.awaiting_confirmation and not record.revoked_on),
        "authorisation_form": authorisation_form or AuthorisationForm(accounts=_staff_accounts(),
                                                                      initial={"valid_from": today})},
        status=status)


@action_required("accounts")
@require_POST
def staff_authorisation_grant(request):
    form = AuthorisationForm(request.POST, accounts=_staff_accounts())
    if form.is_valid():
        data = form.cleaned_data
        try:
            record = account_services.authorisation_grant(account=data["account"], work=data["work"],
                                                  valid_from=data["valid_from"], valid_until=data["valid_until"],
                                                  user=request.user)
        except account_services.AccountRefused as refused:
            form.add_error("account", str(refused))
        except ValidationError as invalid:
            add_errors(form, invalid)
        else:
            pending = (" It holds once a second lab administrator (or, in a laboratory with one, the site's superuser) "
                       "confirms it." if record.awaiting_confirmation else "")
            messages.success(request, f"Authorised {record.user.username}: {record}.{pending}")
            return redirect("calibration:staff")
    return _staff_page(request, StaffInviteForm(), status=400, authorisation_form=form)


@action_required("accounts")
@require_POST
def staff_authorisation_confirm(request, pk: int):
    record = get_object_or_404(Authorisation, pk=pk, user__in=_staff_accounts())
    try:
        account_services.authorisation_confirm(authorisation=record, user=request.user)
    except account_services.AccountRefused as refused:
        messages.error(request, str(refused))
    else:
        messages.success(request, f"Confirmed: {record.user.username} is authorised, {record}.")
    return redirect("calibration:staff")


def _confirm_last(request, refused: account_services.LastOfItsKind, action: str):
    """The page that asks before a change leaves nobody authorised for a kind of work: the same form again,
    with the administrator's confirmation."""
    return render(request, "calibration/confirm_last.html", {
        "message": str(refused), "action": action,
        "fields": [(name, value) for name, values in request.POST.lists() if name not in ("csrfmiddlewaretoken",
                                                                                          "confirm_last")
                   for value in values]}, status=409)


@action_required("accounts")
@require_POST
def staff_authorisation_revoke(request, pk: int):
    record = get_object_or_404(Authorisation, pk=pk, user__in=_staff_accounts())
    try:
        account_services.authorisation_revoke(authorisation=record, user=request.user,
                                      confirm_last=request.POST.get("confirm_last") == "yes")
    except account_services.LastOfItsKind as refused:
        return _confirm_last(request, refused, request.path)
    except account_services.AccountRefused as refused:
        messages.error(request, str(refused))
    else:
        what = "Withdrawn" if record.awaiting_confirmation else "Revoked from today"
        messages.success(request, f"{what}: {record.user.username}, {record.get_work_display().lower()}.")
    return redirect("calibration:staff")


@action_required("accounts")
def staff_accounts(request):
    if request.method != "POST":
        return _staff_page(request, StaffInviteForm())
    form = StaffInviteForm(request.POST)
    if not form.is_valid():
        return _staff_page(request, form, status=400)
    data = form.cleaned_data
    try:
        account = account_services.account_create(
            username=data["username"], roles=tuple(data["roles"]), email=data["email"],
            first_name=data["first_name"], last_name=data["last_name"], title=data["title"], user=request.user,
            invitation=mailer(request))
    except NotMailed as refused:
        form.add_error(None, str(refused))
        return _staff_page(request, form, status=503)
    messages.success(request, f"Invited {account.username}: the link to choose a password was mailed to "
                              f"{account.email}, to them alone.")
    return redirect("calibration:staff")


@action_required("accounts")
@require_POST
def staff_account_update(request, pk: int):
    account = get_object_or_404(User.objects.exclude(membership__isnull=False), pk=pk)
    try:
        account_services.account_update(account=account, roles=tuple(request.POST.getlist("roles")),
                                active=request.POST.get("active") == "on", title=request.POST.get("title"),
                                user=request.user, confirm_last=request.POST.get("confirm_last") == "yes")
    except account_services.LastOfItsKind as refused:
        return _confirm_last(request, refused, request.path)
    except account_services.AccountRefused as refused:
        messages.error(request, str(refused))
    except account_services.AccountUnchanged as unchanged:
        messages.info(request, str(unchanged))
    else:
        messages.success(request, f"Saved the account {account.username}.")
    return redirect("calibration:staff")
