"""Certificates: the workflow actions, previews, downloads, verification and the customers' portal."""

import re
import secrets

from django.conf import settings
from django.contrib import messages
from django.contrib.auth.decorators import login_required
from django.http import Http404, HttpResponse
from django.shortcuts import get_object_or_404, redirect, render
from django.urls import reverse
from django.views.decorators.http import require_POST

from accounts import reentry
from accounts.abilities import action_required
from accounts.invitations import NotMailed, mailer
from accounts.permissions import staff_required
from accounts.throttling import count_hit
from calibration.forms import AccountInviteForm
from calibration.models import Calibration, Camera, Customer
from common import once
from common.clients import client_address
from reports import drafts, selectors, services
from reports.api import camera_model_response
from reports.models import Certificate, CustomerMembership
from reports.reverify import reverify_certificate
from reports.selectors import examination_verdict
from reports.signing import examine

MAX_VERIFY_BYTES = 20 * 1024 * 1024


def _pdf_response(request, certificate: Certificate, *, inline=False) -> HttpResponse:
    pdf = services.certificate_download(certificate=certificate, user=request.user)
    response = HttpResponse(pdf, content_type="application/pdf")
    name = certificate.number + (f"-rev{certificate.revision}" if certificate.revision else "") + ".pdf"
    response["Content-Disposition"] = f'{"inline" if inline else "attachment"}; filename="{name}"'
    response["X-Content-SHA256"] = certificate.sha256
    return response


def _back(request, calibration, message, *, error=False):
    """Back to the calibration's review and sign panel, with the answer in it, in view (issue #22, 3)."""
    (messages.error if error else messages.success)(request, message, extra_tags="workflow")
    return redirect(calibration.get_absolute_url() + "#workflow")


# --- workflow (staff) -------------------------------------------------------


@action_required("calibration")
@require_POST
def calibration_submit(request, pk: int):
    calibration = get_object_or_404(Calibration, pk=pk)
    try:
        services.calibration_submit(calibration=calibration, user=request.user)
    except services.WorkflowError as error:
        return _back(request, calibration, str(error), error=True)
    return _back(request, calibration, "Submitted for review.")


@action_required("review")
@require_POST
def calibration_review(request, pk: int):
    calibration = get_object_or_404(Calibration, pk=pk)
    accept = request.POST.get("decision") == "accept"
    try:
        services.calibration_review(calibration=calibration, user=request.user, accept=accept,
                                    comment=request.POST.get("comment", "")[:2000])
    except services.WorkflowError as error:
        return _back(request, calibration, str(error), error=True)
    return _back(request, calibration, "Accepted; a signatory may issue it." if accept else "Sent back.")


@action_required("review")
@require_POST
def model_check_decision(request, pk: int):
    calibration = get_object_or_404(Calibration, pk=pk)
    try:
        record = services.model_check_decide(calibration=calibration, user=request.user,
                                             cause=request.POST.get("cause", "")[:2000],
                                             decision=request.POST.get("decision", ""))
    except services.WorkflowError as error:
        return _back(request, calibration, str(error), error=True)
    return _back(request, calibration, f"Recorded: {record.get_decision_display()}.")


@action_required("calibration")
@require_POST
def model_check_request(request, pk: int):
    calibration = get_object_or_404(Calibration, pk=pk)
    try:
        services.model_check_request(calibration=calibration, user=request.user,
                                     note=request.POST.get("note", "")[:2000])
    except services.WorkflowError as error:
        return _back(request, calibration, str(error), error=True)
    return _back(request, calibration, "Asked: the calibration waits in the reviewers' queue for their decision.")


@action_required("issue")
@require_POST
def calibration_issue(request, pk: int):
    calibration = get_object_or_404(Calibration, pk=pk)
    if refused := once.refusal(request):
        return _back(request, calibration, refused, error=refused == once.NO_TOKEN)
    try:
        certificate = services.certificate_issue(calibration=calibration, user=request.user,
                                                 password=request.POST.get("password", ""),
                                                 check_password=reentry.as_login(request))
    except services.WorkflowError as error:
        once.release(request)  # nothing was signed: a corrected password may sign with the same form
        return _back(request, calibration, str(error), error=True)
    return _back(request, calibration, f"Issued certificate {certificate.number}.")


@action_required("amend")
@require_POST
def certificate_amend(request, number: str):
    certificate = get_object_or_404(Certificate, number=number, superseded_at__isnull=True)
    if refused := once.refusal(request):
        return _back(request, certificate.calibration, refused, error=refused == once.NO_TOKEN)
    try:
        amendment = services.certificate_amend(certificate=certificate, user=request.user,
                                               password=request.POST.get("password", ""),
                                               reason=request.POST.get("reason", "")[:2000],
                                               check_password=reentry.as_login(request))
    except services.WorkflowError as error:
        once.release(request)
        return _back(request, certificate.calibration, str(error), error=True)
    return _back(request, certificate.calibration, f"Issued amendment {amendment.revision} to {number}.")


@action_required("revise")
@require_POST
def amendment_open(request, number: str):
    """Open a revision of the certificate's calibration to correct it; the user goes to the revision."""
    certificate = get_object_or_404(Certificate, number=number, superseded_at__isnull=True)
    try:
        revision = services.amendment_open(certificate=certificate, user=request.user,
                                           reason=request.POST.get("reason", "")[:2000])
    except services.WorkflowError as error:
        return _back(request, certificate.calibration, str(error), error=True)
    return _back(request, revision, f"Calibration #{revision.pk} opened to correct {number}: change what was "
                                    "wrong, then submit it; its certificate will be the next revision.")


@staff_required
def calibration_preview(request, pk: int):
    """The draft certificate, watermarked DRAFT; never stored."""
    calibration = get_object_or_404(Calibration, pk=pk)
    if not any(p.reductions.exists() for p in calibration.plates.all()):
        raise Http404("No reduced plate yet")
    pdf = drafts.draft_pdf(calibration, request.user)  # typeset ahead when it became ready (reports/drafts.py)
    response = HttpResponse(pdf, content_type="application/pdf")
    response["Content-Disposition"] = f'inline; filename="draft-calibration-{calibration.pk}.pdf"'
    return response


@staff_required
def certificate_pdf(request, number: str):
    return _pdf_response(request, selectors.certificate_revision(number, request.GET.get("revision")))


@staff_required
def certificate_camera_model(request, number: str):
    certificate = selectors.certificate_revision(number, request.GET.get("revision"))
    return _camera_model(request, certificate, back=certificate.calibration)


@action_required("reverify")
@require_POST
def certificate_reverify(request, number: str):
    """Re-reduce one issued certificate's plates and compare every certified figure (the auditor's check)."""
    certificate = selectors.certificate_revision(number, request.POST.get("revision"))
    differences = reverify_certificate(certificate)
    return render(request, "reports/reverify.html", {"certificate": certificate, "differences": differences})


# --- customers: invitations and the portal ---------------------------------


@action_required("invite")
def customer_invite(request, pk: int):
    customer = get_object_or_404(Customer, pk=pk)
    form = AccountInviteForm(request.POST if request.method == "POST" else None)
    if request.method == "POST" and form.is_valid():
        try:
            user = services.customer_invite(customer=customer, username=form.cleaned_data["username"],
                                            email=form.cleaned_data["email"], invited_by=request.user,
                                            invitation=mailer(request))
        except NotMailed as refused:
            form.add_error(None, str(refused))
            return render(request, "reports/invite.html", {"customer": customer, "form": form}, status=503)
        messages.success(request, f"Invited {user.username}: the link to choose a password was mailed to "
                                  f"{user.email}, to them alone.")
        return redirect(customer)
    return render(request, "reports/invite.html", {"customer": customer, "form": form},
                  status=400 if request.method == "POST" else 200)


def _membership(request) -> CustomerMembership:
    membership = getattr(request.user, "membership", None)
    if membership is None:
        raise Http404("Not a customer account")
    return membership


@login_required
def portal(request):
    membership = _membership(request)
    certificates = list(selectors.issued_certificates(customer=membership.customer)
                        .select_related("certified", "calibration__camera"))
    latest = {}  # each camera's newest current certificate
    for certificate in certificates:
        if certificate.is_current:
            camera_id = certificate.calibration.camera_id
            if camera_id not in latest or certificate.issued_at > latest[camera_id].issued_at:
                latest[camera_id] = certificate
    cameras = [(camera, latest.get(camera.pk)) for camera in selectors.customer_cameras(membership.customer)]
    return render(request, "reports/portal.html", {
        "customer": membership.customer,
        "cameras": cameras,
        # every certificate issued to this customer, with the camera as the certificate states it
        "certificates": certificates,
    })


@login_required
def portal_camera(request, pk: int):
    membership = _membership(request)
    camera = get_object_or_404(Camera, pk=pk, customer=membership.customer)
    return render(request, "reports/portal_camera.html", {
        "camera": camera, "certificates": selectors.issued_certificates(customer=membership.customer, camera=camera),
    })


@login_required
def portal_certificate_pdf(request, number: str):
    membership = _membership(request)
    certificate = selectors.certificate_revision(number, request.GET.get("revision"), customer=membership.customer)
    return _pdf_response(request, certificate)


@login_required
def portal_camera_model(request, number: str):
    membership = _membership(request)
    certificate = selectors.certificate_revision(number, request.GET.get("revision"), customer=membership.customer)
    camera = certificate.calibration.camera
    back = reverse("reports:portal-camera", args=[camera.pk]) if camera.customer_id == membership.customer_id \
        else reverse("reports:portal")
    return _camera_model(request, certificate, back=back)


def _camera_model(request, certificate, *, back):
    """The camera model file, or back to the page with the reason (no fiducials, a bad pixel size)."""
    target = request.GET.get("format", "")
    try:
        fit = selectors.camera_model(certificate, target, request.GET.get("pixel_mm"))
    except ValueError as reason:
        messages.error(request, f"No camera model for {certificate.number}: {reason}.")
        return redirect(back)
    return camera_model_response(certificate, target, fit)


# --- verification (public) --------------------------------------------------


def dcc_reftypes(request):
    """The documentation of the laboratory's refTypes (docs/DCC.md: each quantity, its refType, unit and meaning),
    which every DCC's refTypeDefinitions link to: public, as the Markdown text it is."""
    return HttpResponse(selectors.dcc_documentation(), content_type="text/markdown; charset=utf-8")


def verify(request, number: str):
    """Anyone may check a PDF against the issued revisions of a number; what the certificate
    states (camera serial, SHA-256) is shown only with the key printed in its link and QR code,
    so that numbers cannot be walked for the laboratory's customers' cameras."""
    if _verification_throttled(request):
        return render(request, "reports/verify.html", {"number": number, "throttled": True}, status=429)
    revisions = list(Certificate.objects.filter(number=number).order_by("revision"))
    key = request.GET.get("key", "")
    keyed_revision = next((r for r in revisions if key and r.verification_key
                           and secrets.compare_digest(key, r.verification_key)), None)
    keyed = keyed_revision is not None
    checked = _checked_upload(request, number) if request.method == "POST" and revisions else None
    status = 200 if revisions else 404
    return render(request, "reports/verify.html", {"number": number, "revisions": revisions, "checked": checked,
                                                    "keyed": keyed, "keyed_revision": keyed_revision,
                                                    "key": key if keyed else ""}, status=status)


def _checked_upload(request, number: str = ""):
    """The uploaded PDF or DCC examined (its signature, and the issued revision it is), in the audit log;
    None, with a message, when no file came or it is too large."""
    upload = request.FILES.get("pdf")
    if upload is None:
        messages.error(request, "Choose the PDF or DCC file to check.")
        return None
    if upload.size > MAX_VERIFY_BYTES:
        messages.error(request, "That file is larger than any certificate.")
        return None
    verdict = examination_verdict(examine(b"".join(upload.chunks())), number)
    matched = verdict.certificate if verdict.byte_identical else None
    services.verification_record(number=number or (verdict.certificate.number if verdict.certificate else ""),
                                 sha256=verdict.examination.sha256, matched=matched, user=request.user,
                                 address=client_address(request))
    return verdict


def verify_number(request):
    """The verify page's own form: a number typed in goes to that number's page; a file uploaded here says
    itself which certificate it is."""
    if request.method == "POST":
        if _verification_throttled(request):
            return render(request, "reports/verify.html", {"number": "", "ask": True, "throttled": True}, status=429)
        return render(request, "reports/verify.html", {"number": "", "ask": True,
                                                        "checked": _checked_upload(request)})
    number = request.GET.get("number", "").strip().upper()[:20]
    if number and not re.fullmatch(r"[A-Z0-9-]+", number):
        return render(request, "reports/verify.html", {"number": "", "ask": True, "number_error": (
            "A certificate number has letters, digits and hyphens only, such as CAL-2026-0001.")}, status=400)
    if number:
        return redirect("reports:verify", number=number)
    return render(request, "reports/verify.html", {"number": "", "ask": True})


def _verification_throttled(request) -> bool:
    """Too many requests from one address in this minute (counted atomically): page views and uploads each
    have their own limit, VERIFY_RATE_PER_MINUTE and VERIFY_UPLOADS_PER_MINUTE, so that a flood of files
    to check never stops a customer reading a certificate's page, and page views never let more files
    through."""
    if request.method == "POST":
        return count_hit(f"verify-upload:{client_address(request)}", 60) > settings.VERIFY_UPLOADS_PER_MINUTE
    return count_hit(f"verify:{client_address(request)}", 60) > settings.VERIFY_RATE_PER_MINUTE
