"""The certificate workflow: submit, review, issue, amend.

Separation of duties: the reviewer of a calibration is never a person who
uploaded its r-tables or made its reductions. Issuing needs the signatory's
password, draws the next number of the year under a row lock (no repeats,
no gaps), renders the PDF once and stores its bytes (file storage) and SHA-256; the
calibration is then frozen.
"""

import hashlib
import secrets

from django.db import IntegrityError, transaction
from django.utils import timezone

from accounts import reentry
from accounts.roles import CUSTOMER, SIGNATORY
from accounts.services import account_create
from calibration import plots
from calibration.models import Calibration, CertifiedEvaluation, ModelCheckDecision
from calibration.selectors import calibration_summary
from calibration.services import calibration_revise
from common import events, storage
from common.events import EventKind
from reports import abilities, dcc, drafts, signing
from reports.certification import (
    NotCertifiable,
    adjusted_figures,
    certified_figures_and_key,
    evaluation_inputs,
    stored_evaluation,
)
from reports.models import Certificate, CertificateCounter, CustomerMembership, WorkflowEvent
from reports.pdf import render_certificate
from reports.readiness import decision_settles, needs_decision, readiness
from reports.selectors import open_decision_request
from reports.signing_keys import SigningError


class WorkflowError(Exception):
    """A workflow step that is not allowed now, with the reason in words (and, refused by the readiness
    list, its blocking items)."""

    def __init__(self, message: str, items=()):
        super().__init__(message)
        self.items = tuple(items)


def _locked(calibration: Calibration) -> Calibration:
    return Calibration.objects.select_for_update().get(pk=calibration.pk)


def _check(ability) -> None:
    if not ability:
        raise WorkflowError(ability.reason)


def _ready(calibration: Calibration) -> None:
    """Submit, Accept and Issue refuse while a blocking item of the readiness list stands, with every reason."""
    found = readiness(calibration)
    if not found.ready:
        raise WorkflowError(found.refusal(), found.blocking)


def calibration_submit(*, calibration: Calibration, user) -> Calibration:
    with transaction.atomic(durable=True):
        calibration = _locked(calibration)
        _check(abilities.submit(user, calibration))
        _certified(calibration)  # the reviewer reviews the certified figures: they must exist
        _ready(calibration)
        calibration.status = Calibration.Status.SUBMITTED
        calibration.save(update_fields=["status"])
        WorkflowEvent.objects.create(calibration=calibration, kind=WorkflowEvent.Kind.SUBMITTED, user=user)
        events.record(EventKind.SUBMISSION, user=user, obj=calibration)
        drafts.schedule(calibration)  # for the reviewer's first preview, once this commits
    return calibration


def calibration_review(*, calibration: Calibration, user, accept: bool, comment: str = "") -> Calibration:
    with transaction.atomic(durable=True):
        calibration = _locked(calibration)
        _check(abilities.review(user, calibration))
        if not accept and not comment.strip():
            raise WorkflowError("Say why the calibration is sent back.")
        if accept:
            _ready(calibration)
        calibration.status = Calibration.Status.ACCEPTED if accept else Calibration.Status.IN_PROGRESS
        calibration.save(update_fields=["status"])
        WorkflowEvent.objects.create(
            calibration=calibration, user=user, comment=comment,
            kind=WorkflowEvent.Kind.ACCEPTED if accept else WorkflowEvent.Kind.RETURNED,
            # the evaluation the reviewer saw: an issue of any other is refused
            evaluation_key=certified_figures_and_key(calibration)[1] if accept else "",
        )
        events.record(EventKind.REVIEW, user=user, obj=calibration,
                     data={"accepted": accept, "comment": comment})
    if accept:
        _prepare_issue(calibration)  # so that issuing it renders in well under 1.5 s on any server
    return calibration


def model_check_decide(*, calibration: Calibration, user, cause: str, decision: str) -> ModelCheckDecision:
    """A reviewer records why the model check of the calibration's current evaluation failed and what is
    done: refit with another model, remeasure, or issue with the Birge-scaled uncertainty (the one decision
    that lets it go on, printed on the certificate). An audit event; the evaluation is stored first."""
    cause = cause.strip()
    if not cause:
        raise WorkflowError("Say what the residuals show: the cause of the failed model check.")
    if decision not in ModelCheckDecision.Decision.values:
        raise WorkflowError(f"Choose a decision: {', '.join(ModelCheckDecision.Decision.labels)}.")
    with transaction.atomic(durable=True):
        calibration = _locked(calibration)
        _check(abilities.decide_model_check(user, calibration))
        evaluation = _failed_evaluation(calibration)
        record = ModelCheckDecision(calibration=calibration, inputs_key=evaluation.inputs_key, cause=cause,
                                    decision=decision, decided_by=user)
        record.full_clean()
        record.save()
        WorkflowEvent.objects.create(calibration=calibration, kind=WorkflowEvent.Kind.DECIDED, user=user,
                                     comment=f"{record.get_decision_display()}: {cause}")
        events.record(EventKind.MODEL_CHECK_DECIDED, user=user, obj=calibration, data={
            "model_check_decision": decision, "cause": cause, "inputs_key": evaluation.inputs_key,
            "sigma0": evaluation.result["model_check"]["sigma0"]})
        drafts.schedule(calibration)  # typeset if the decision was its last blocker (the job checks, later)
    return record


def model_check_request(*, calibration: Calibration, user, note: str = "") -> WorkflowEvent:
    """The technician asks a reviewer to decide on the failed model check of the calibration's current
    evaluation (stored first): the calibration waits in the reviewers' queue until one decides. An audit
    event; asking again while a request is open changes nothing."""
    with transaction.atomic(durable=True):
        calibration = _locked(calibration)
        _check(abilities.request_decision(user, calibration))
        evaluation = _failed_evaluation(calibration)
        latest = ModelCheckDecision.objects.filter(calibration=calibration, inputs_key=evaluation.inputs_key).order_by(
            "-decided_at", "-id").first()
        if decision_settles(evaluation.result, latest):
            raise WorkflowError("A reviewer has decided on this evaluation's model check already.")
        events_newest_first = calibration.workflow_events.order_by("-created_at", "-id")
        if (waiting := open_decision_request(events_newest_first)) is not None:
            return waiting
        request = WorkflowEvent.objects.create(calibration=calibration, kind=WorkflowEvent.Kind.DECISION_REQUESTED,
                                               user=user, comment=note.strip(), evaluation_key=evaluation.inputs_key)
        events.record(EventKind.DECISION_ASKED, user=user, obj=calibration, data={
            "model_check_decision_requested": evaluation.inputs_key,
            "sigma0": evaluation.result["model_check"]["sigma0"], "note": note.strip()})
    return request


def _prepare_issue(calibration: Calibration) -> None:
    """Evaluate the certified figures and draw the print figures of every plate ahead of issue.

    Both are kept (the evaluation in the database, the figures in the shared
    cache), so the signing request only lays the certificate out."""
    try:
        certified_evaluation(calibration=calibration)
    except NotCertifiable:
        pass  # the signing request refuses it with the reason
    for item in calibration_summary(calibration).plates:
        if item.reduction is not None:
            plots.plate_figures(item.reduction.result, print_=True)


def _check_signatory(user, password: str, check_password: reentry.PasswordCheck):
    """The signatory re-enters their password, checked as the caller says (``accounts/reentry.py``): through a
    page or the API it is a login like any other (counted, and locked after repeated failures); without one
    (``load_demo``, scripts) against the account directly."""
    _check(abilities.sign(user))
    if not password:  # not a failed login: nothing was typed
        raise WorkflowError("Type your password to sign.")
    try:
        signed = check_password(user, password)
    except reentry.LockedOut:  # this session's own failures, from this address
        raise WorkflowError("Too many failed passwords: signing is locked for a while.") from None
    if not signed:
        raise WorkflowError("The password is not right; the certificate was not signed.")


def _accepted_in_review(calibration: Calibration, contributors: set[int]) -> None:
    """What the signature rests on, checked as the audit log sealed it: the calibration's status, and the
    newest acceptance in review, by someone who did not make the calibration what it is. A status set to
    "accepted" in the database, or an acceptance written or edited there, is refused."""
    acceptance = (WorkflowEvent.objects.filter(calibration=calibration).exclude(kind=WorkflowEvent.Kind.DECIDED)
                  .order_by("-id").first())
    if acceptance is None or acceptance.kind != WorkflowEvent.Kind.ACCEPTED:
        raise WorkflowError(f"Calibration #{calibration.pk} has no acceptance in review as its last step: it is not "
                            "issued. The laboratory's administrator should run verify_audit.")
    for record, what in ((calibration, f"calibration #{calibration.pk}"), (acceptance, "its acceptance in review")):
        if changed := events.unsealed(record):
            raise WorkflowError(f"Not issued: {what} differs from what the audit log sealed ({', '.join(changed)}): "
                                "it was changed outside the application. The laboratory's administrator should run "
                                "verify_audit.")
    if acceptance.user_id in contributors:
        raise WorkflowError(f"Not issued: calibration #{calibration.pk} was accepted by one who measured, reduced or "
                            "changed it.")
    if acceptance.evaluation_key and acceptance.evaluation_key != certified_figures_and_key(calibration)[1]:
        raise WorkflowError(f"Not issued: the certified figures of calibration #{calibration.pk} are no longer those "
                            "the reviewer accepted (an input changed since: an equipment certificate, the "
                            "calibrator's configuration, a setting). A reviewer reviews it again: send it back.")


def _next_number(year: int) -> str:
    counter, _ = CertificateCounter.objects.select_for_update().get_or_create(year=year)
    # get_or_create may have raced another transaction on a new year; lock the row now.
    counter = CertificateCounter.objects.select_for_update().get(pk=counter.pk)
    counter.last += 1
    counter.save(update_fields=["last"])
    return f"CAL-{year}-{counter.last:04d}"


def certificate_issue(*, calibration: Calibration, user, password: str,
                      check_password: reentry.PasswordCheck = reentry.directly) -> Certificate:
    # before the password: a calibration that cannot be issued (already issued, not accepted, signed by one
    # who made it) is refused for that, and a password typed at it never counts as a failure; all of it is
    # checked again under the lock below
    _check(abilities.issue(user, Calibration.objects.get(pk=calibration.pk)))
    _check_signatory(user, password, check_password)
    with transaction.atomic(durable=True):
        calibration = _locked(calibration)
        made = abilities.contributors(calibration)  # once: the signatory's ability and the acceptance ask
        _check(abilities.issue(user, calibration, made))
        _ready(calibration)
        current = calibration.certificates.filter(superseded_at__isnull=True).first()
        if current is not None:  # whatever moved its status back: it is issued once, then amended
            raise WorkflowError(f"Calibration #{calibration.pk} already has certificate {current}; "
                                "a correction is an amendment of it.")
        _accepted_in_review(calibration, made)
        now = timezone.now()
        if calibration.revises_id is not None:
            certificate = _issue_revision(calibration=calibration, user=user, now=now)
        else:
            number = _next_number(now.year)
            certificate = _store(calibration=calibration, number=number, revision=0, user=user, issued_at=now)
            WorkflowEvent.objects.create(calibration=calibration, kind=WorkflowEvent.Kind.ISSUED, user=user,
                                         comment=number)
            events.record(EventKind.ISSUE, user=user, obj=certificate,
                         data={"number": number, "revision": 0, "sha256": certificate.sha256})
        calibration.status = Calibration.Status.ISSUED
        calibration.save(update_fields=["status"])
    return certificate


def amendment_open(*, certificate: Certificate, user, reason: str) -> Calibration:
    """Open a revision of an issued certificate's calibration to correct it (ISO/IEC 17025 7.8.8): a draft
    copy of its plates, files, reductions and conditions (``calibration_revise``) that the technician
    changes and that goes through readiness, review and issue again. Its certificate is the next revision
    of the number, states the reason and what changed, and supersedes the current one, whose PDF stays as
    issued. An audit event."""
    reason = reason.strip()
    if not reason:
        raise WorkflowError("An amendment needs its reason: what is wrong, and why it is corrected.")
    with transaction.atomic(durable=True):
        current = Certificate.objects.select_for_update().get(pk=certificate.pk)
        _locked(current.calibration)  # one revision at a time: a second request waits, then is refused
        _check(abilities.revise(user, current))
        revision = calibration_revise(calibration=current.calibration, user=user, reason=reason)
        for calibration, comment in ((current.calibration, f"revision #{revision.pk} opened to correct "
                                                           f"{current}: {reason}"),
                                     (revision, f"opened to correct {current}: {reason}")):
            WorkflowEvent.objects.create(calibration=calibration, kind=WorkflowEvent.Kind.REVISION, user=user,
                                         comment=comment)
        events.record(EventKind.REVISION_OPENED, user=user, obj=current, data={
            "action": "revision opened", "number": current.number, "revision": current.revision,
            "calibration": revision.pk, "reason": reason})
    return revision


def _issue_revision(*, calibration: Calibration, user, now) -> Certificate:
    """The certificate of a revision: the next revision of the number it corrects, superseding it."""
    revised = (Certificate.objects.select_for_update()
               .filter(calibration=calibration.revises_id, superseded_at__isnull=True).first())
    if revised is None:
        raise WorkflowError(f"Calibration #{calibration.revises_id}, which this one corrects, has no current "
                            "certificate to amend.")
    revised.superseded_at = now  # recorded in its history; its PDF bytes never change
    revised.save(update_fields=["superseded_at"])
    amendment = _store(calibration=calibration, number=revised.number, revision=revised.revision + 1, user=user,
                       issued_at=now, amends=revised, reason=calibration.amendment_reason)
    comment = f"{revised.number} amendment {amendment.revision}: {calibration.amendment_reason}"
    for corrected in (calibration, revised.calibration):
        WorkflowEvent.objects.create(calibration=corrected, kind=WorkflowEvent.Kind.AMENDED, user=user,
                                     comment=comment)
    events.record(EventKind.AMENDMENT, user=user, obj=amendment, data={
        "number": amendment.number, "revision": amendment.revision, "supersedes": revised.sha256,
        "sha256": amendment.sha256, "reason": calibration.amendment_reason, "calibration": calibration.pk,
        "corrects": revised.calibration_id})
    return amendment


def certificate_amend(*, certificate: Certificate, user, password: str, reason: str,
                      check_password: reentry.PasswordCheck = reentry.directly) -> Certificate:
    """An administrative amendment (an address, a name): a new revision of an issued certificate from the same
    calibration, which says it changes no result; the earlier one is marked superseded, its bytes untouched.
    A correction of results opens a revision instead (``amendment_open``)."""
    _check_signatory(user, password, check_password)
    if not reason.strip():
        raise WorkflowError("An amendment needs its reason: what changed and why.")
    with transaction.atomic(durable=True):
        current = Certificate.objects.select_for_update().get(pk=certificate.pk)
        _check(abilities.amend(user, current))
        if current.certified is not None and current.certified.inputs_key != certified_figures_and_key(
                current.calibration)[1]:
            raise WorkflowError(f"An administrative amendment changes no result, but {current}'s figures would "
                                "change: an input changed since it was issued (an equipment certificate, the "
                                "calibrator's configuration, a setting). Correct the results by a revision.")
        now = timezone.now()
        current.superseded_at = now  # recorded in its history; its PDF bytes never change
        current.save(update_fields=["superseded_at"])
        amendment = _store(calibration=current.calibration, number=current.number, revision=current.revision + 1,
                           user=user, issued_at=now, amends=current, reason=reason)
        WorkflowEvent.objects.create(calibration=current.calibration, kind=WorkflowEvent.Kind.AMENDED, user=user,
                                     comment=f"{current.number} amendment {amendment.revision}: {reason}")
        events.record(EventKind.AMENDMENT, user=user, obj=amendment, data={
            "number": amendment.number, "revision": amendment.revision, "supersedes": current.sha256,
            "sha256": amendment.sha256, "reason": reason})
    return amendment


# letters and digits a reader cannot confuse (no 0/O, 1/l/I) and no "-" or "_": a link printed with its key may
# end a line, where a reader or a text extractor takes a "-" for a hyphenation and drops it
KEY_ALPHABET = "23456789ABCDEFGHJKLMNPQRSTUVWXYZabcdefghijkmnopqrstuvwxyz"


def verification_key() -> str:
    """A certificate's verification key: 20 characters of 57, 116 bits."""
    return "".join(secrets.choice(KEY_ALPHABET) for _ in range(20))


def _store(*, calibration, number, revision, user, issued_at, amends=None, reason="") -> Certificate:
    summary = calibration_summary(calibration)
    profile = getattr(user, "staff_profile", None)  # their title, else the role they sign in
    role = profile.title if profile is not None and profile.title.strip() else SIGNATORY
    evaluation = _certified(calibration)
    key = verification_key()
    certificate = Certificate(
        number=number, revision=revision, calibration=calibration, amends=amends, reason=reason,
        issued_at=issued_at, signatory=user, signatory_role=role, certified=evaluation,
        # an amendment stays with the customer the certificate was issued to
        customer=amends.customer if amends is not None else calibration.camera.customer,
        snapshot=snapshot(calibration), verification_key=key,
    )
    # the DCC signed first, as page 1 names it by its SHA-256; then inside the PDF, the PDF signed over all of
    # it (reports/signing.py)
    try:
        document = signing.signed_dcc(dcc.dcc_document(certificate))
        certificate.dcc_sha256 = hashlib.sha256(document).hexdigest()
        pdf = render_certificate(calibration=calibration, number=number, revision=revision, issued_at=issued_at,
                                 signatory=user, signatory_role=role, amends=amends, reason=reason,
                                 verification_key=key, dcc_sha256=certificate.dcc_sha256,
                                 dcc_uuid=certificate.dcc_uuid)
        pdf = signing.attach_and_sign(pdf, document, number=number, revision=revision, issued_at=issued_at)
    except SigningError as error:  # the key, or the timestamp authority (its answer, or none): nothing is saved
        raise WorkflowError(f"Not signed: {error}. Nothing was issued; try again, or ask the laboratory's "
                            "administrator (README, Signing key).") from None
    certificate.sha256 = hashlib.sha256(pdf).hexdigest()
    certificate.stored_as = storage.name_for("certificates", certificate.sha256, ".pdf")
    certificate.dcc_stored_as = storage.name_for("certificates", certificate.dcc_sha256, ".dcc.xml")
    certificate.full_clean(exclude=["amends"])
    certificate.save()
    certificate.reductions.set([p.reduction for p in summary.plates])
    # last, as for uploads: a refused record leaves no file
    storage.put(certificate.dcc_stored_as, document, certificate.dcc_sha256)
    storage.put(certificate.stored_as, pdf, certificate.sha256)
    return certificate


def _failed_evaluation(calibration):
    """The calibration's stored evaluation, whose model check failed or whose blunder test names a reading;
    refused when neither."""
    evaluation = _certified(calibration)
    if not needs_decision(evaluation.result):
        raise WorkflowError("The model check passed and no reading is named: there is nothing to decide.")
    return evaluation


def _certified(calibration):
    """The adjustment the certificate states; a calibration that cannot be certified is refused."""
    try:
        return certified_evaluation(calibration=calibration)
    except NotCertifiable as reason:
        raise WorkflowError(f"The certified figures cannot be computed: {reason}.") from None


def snapshot(calibration) -> dict:
    """What a certificate states about the world, as it is at issue."""
    camera, configuration = calibration.camera, calibration.configuration
    customer = camera.customer
    return {
        "customer": {"id": customer.pk, "name": customer.name, "address": customer.address,
                     "street": customer.street, "post_code": customer.post_code, "city": customer.city,
                     "country": customer.country},
        "camera": {"id": camera.pk, "make": camera.make, "model": camera.model, "serial": camera.serial,
                   "lens_make": camera.lens_make, "lens_model": camera.lens_model, "lens_serial": camera.lens_serial,
                   "nominal_focal_length_mm": str(camera.nominal_focal_length_mm or ""), "format": camera.format},
        "calibrator": {"id": configuration.calibrator.pk, "name": configuration.calibrator.name,
                       "serial": configuration.calibrator.serial},
        "configuration": {"id": configuration.pk, "file_name": configuration.file_name,
                          "sha256": configuration.sha256, "traceability": configuration.traceability,
                          # the calibration certificate of its collimator angles (the DCC states it as references)
                          "certificate_issuer": configuration.certificate_issuer,
                          "certificate_number": configuration.certificate_number,
                          "certificate_sha256": configuration.certificate_sha256,
                          "calibrated_on": str(configuration.calibrated_on or ""),
                          "calibration_due": str(configuration.calibration_due or "")},
        "taken": "at issue",
    }


def certificate_download(*, certificate: Certificate, user, via: str = "") -> bytes:
    """The stored PDF, read and checked first (a damaged file is no download), and the download in the audit log."""
    pdf = certificate.pdf
    events.record(EventKind.DOWNLOAD, user=user, obj=certificate, data={
        "number": certificate.number, "revision": certificate.revision, **({"via": via} if via else {})})
    return pdf


def verification_record(*, number: str, sha256: str, matched: Certificate | None, user=None, address: str = ""):
    """A check of a PDF against a certificate number, in the audit log (who checked what, and the answer)."""
    events.record(EventKind.VERIFICATION, user=user, data={
        "number": number, "sha256": sha256, "identical_to_revision": matched.revision if matched else None,
        "address": address})


def customer_invite(*, customer, username: str, email: str = "", invited_by=None, password: str | None = None,
                    invitation=None):
    """A customer's account, without a password until they choose one through their invitation link
    (``invitation(user)``, mailed last in the transaction: when it cannot be sent, nothing is saved)."""
    with transaction.atomic(durable=True):
        user = account_create(username=username, email=email, password=password, roles=(CUSTOMER,), user=invited_by)
        membership = CustomerMembership.objects.create(user=user, customer=customer, invited_by=invited_by)
        events.record(EventKind.RECORD, user=invited_by, obj=membership, data={
            "action": "invited", "customer": customer.pk, "username": username, "email": email})
        if invitation is not None:
            invitation(user)
    return user


def certified_evaluation(*, calibration: Calibration) -> CertifiedEvaluation:
    """The stored adjustment of the calibration's plates as they are now, evaluated and
    stored on first use (submission, acceptance and issue call it; the certificate points to it).

    Raises
    ------
    NotCertifiable
        No plates, a plate without a reduction, a plate reduced on another
        configuration than the calibration's, or plates the adjustment refuses.
    """
    plates, inputs, key_material, key = evaluation_inputs(calibration)
    stored = stored_evaluation(calibration, key)
    if stored is not None:
        return stored
    result = adjusted_figures(calibration, plates, inputs)
    try:
        with transaction.atomic():
            return CertifiedEvaluation.objects.create(calibration=calibration, inputs_key=key,
                                                      inputs=key_material, result=result)
    except IntegrityError:  # evaluated at the same moment elsewhere: the same inputs give the same result
        return CertifiedEvaluation.objects.get(calibration=calibration, inputs_key=key)
