"""The workflow's abilities (accounts/abilities.py has the records'): submit, review, issue, amend.

One rule each, used by the services (which raise WorkflowError with the
reason) and by the calibration page (which shows a button only when its
ability is allowed, and the reason when the user can act on it).
"""

from django.conf import settings

from accounts.abilities import ALLOWED, Ability, authorised_for, may, refused
from calibration.models import Calibration, FiducialFile, Reduction, RTable, Specification
from calibration.selectors import calibration_summary
from calibration.services import EDITED, change_calibration
from common.countries import is_country_code

LAB_ADDRESS_MISSING = ("The laboratory's address is not set (LAB_ADDRESS, README \"Configuration\"): a certificate "
                       "states it, so none is issued or amended until it is.")


def contributors_of(calibrations) -> dict[int, set[int]]:
    """Who made each calibration what it is (five queries): its technician (for a revision, who opened it),
    whoever uploaded its r-tables or fiducial files or made its reductions (a revision's copies keep their
    makers), and whoever created or changed the calibration (its conditions, its parameters) or its
    customer's specification, by the records' history (the entries of an edit, not of a workflow step, which
    the history names too). None of them decides, reviews or signs it."""
    ids = [c.pk for c in calibrations]
    found = {c.pk: {c.technician_id} - {None} for c in calibrations}
    for model, field in ((RTable, "uploaded_by"), (FiducialFile, "uploaded_by"), (Reduction, "created_by")):
        for calibration, user in (model.objects.filter(plate__calibration__in=ids, **{f"{field}__isnull": False})
                                  .values_list("plate__calibration", field).distinct()):
            found[calibration].add(user)
    for history, key in ((Calibration.history, "id"), (Specification.history, "calibration_id")):
        edits = history.filter(**{f"{key}__in": ids}, history_user__isnull=False, history_change_reason=EDITED)
        for calibration, user in edits.values_list(key, "history_user").distinct():
            found[calibration].add(user)
    return found


def reviewers_of(calibrations) -> dict[int, set[int]]:
    """Who reviewed each calibration: accepted it, by the workflow's events, or decided on its failed model
    check, it or any calibration it revises (a revision re-certifies what they reviewed); two queries, and
    one per generation of revisions. None of them signs it."""
    from calibration.models import ModelCheckDecision
    from reports.models import WorkflowEvent

    lines = {c.pk: {c.pk} for c in calibrations}  # each calibration and those it revises
    parents = {c.pk: c.revises_id for c in calibrations if c.revises_id}
    while parents:
        for child, parent in parents.items():
            for line in lines.values():
                if child in line:
                    line.add(parent)
        parents = dict(Calibration.objects.filter(pk__in=set(parents.values()), revises__isnull=False)
                       .values_list("pk", "revises"))
    reviewed = {}
    ids = set().union(*lines.values()) if lines else set()
    for calibration, user in WorkflowEvent.objects.filter(
            calibration__in=ids, kind=WorkflowEvent.Kind.ACCEPTED).values_list("calibration", "user"):
        reviewed.setdefault(calibration, set()).add(user)
    for calibration, user in ModelCheckDecision.objects.filter(calibration__in=ids).values_list(
            "calibration", "decided_by"):
        reviewed.setdefault(calibration, set()).add(user)
    return {pk: set().union(*(reviewed.get(member, set()) for member in line)) for pk, line in lines.items()}


def contributors(calibration: Calibration) -> set[int]:
    return contributors_of([calibration])[calibration.pk]


def reviewers(calibration: Calibration) -> set[int]:
    return reviewers_of([calibration])[calibration.pk]


def submit(user, calibration: Calibration) -> Ability:
    if not calibration.is_editable:
        return Ability(False, f"Only a calibration in progress can be submitted; this one is "
                              f"{calibration.get_status_display().lower()}.")
    if not (role := may(user, "calibration")):
        return role if role.actionable else Ability(False, "Only a technician submits a calibration for review.")
    if not (work := authorised_for(user, "calibration")):
        return work
    summary = calibration_summary(calibration)
    if not summary.plates or any(p.reduction is None for p in summary.plates):
        return refused("Every plate needs a reduction before the calibration is submitted.")
    return ALLOWED


def review(user, calibration: Calibration, known_contributors: set[int] | None = None) -> Ability:
    """``known_contributors``: the calibration's, when a list has fetched them for all its rows."""
    if calibration.status != Calibration.Status.SUBMITTED:
        return Ability(False, "Only a submitted calibration can be reviewed.")
    if not (role := may(user, "review")):
        return role if role.actionable else Ability(False, "Only a reviewer reviews a calibration.")
    if not (work := authorised_for(user, "review")):
        return work
    if user.pk in (known_contributors if known_contributors is not None else contributors(calibration)):
        return refused("You measured, reduced or changed this calibration; another reviewer must review it.")
    return ALLOWED


def decide_model_check(user, calibration: Calibration, known_contributors: set[int] | None = None) -> Ability:
    """A reviewer who did not measure it records the decision on a failed model check, before issue."""
    if calibration.status in (Calibration.Status.ACCEPTED, Calibration.Status.ISSUED):
        return Ability(False, "The decision on the model check is taken before the calibration is accepted.")
    if not (role := may(user, "review")):
        return role if role.actionable else Ability(False, "Only a reviewer decides on a failed model check.")
    if not (work := authorised_for(user, "review")):
        return work
    if user.pk in (known_contributors if known_contributors is not None else contributors(calibration)):
        return refused("You measured, reduced or changed this calibration; another reviewer must decide.")
    return ALLOWED


def request_decision(user, calibration: Calibration) -> Ability:
    """A technician who has the calibration in hand asks a reviewer to decide on its failed model check."""
    return change_calibration(user, calibration)


def lab_country_problem() -> str:
    """Why the laboratory's country cannot be stated in a DCC ('' when it can)."""
    if not settings.LAB_COUNTRY:
        return "the laboratory's country is not set (LAB_COUNTRY): the DCC states it"
    if not is_country_code(settings.LAB_COUNTRY):
        return (f"the laboratory's country {settings.LAB_COUNTRY!r} (LAB_COUNTRY) is not an ISO 3166-1 alpha-2 "
                "country code: the DCC states it, and PTB's rule checker refuses any other")
    return ""


def lab_address() -> Ability:
    """The laboratory's address and country, which every certificate and its DCC state."""
    if not settings.LAB_ADDRESS.strip():
        return refused(LAB_ADDRESS_MISSING)
    if problem := lab_country_problem():
        return refused(f"{problem[0].upper()}{problem[1:]}; no certificate is issued or amended until it is "
                       "(README \"Configuration\").")
    return ALLOWED


def sign(user) -> Ability:
    """Sign a certificate (issue or amend): a signatory's, while the laboratory's address is set."""
    if not (role := may(user, "issue")):
        return role if role.actionable else Ability(False, "Only a signatory issues certificates.")
    if not (work := authorised_for(user, "issue")):
        return work
    return lab_address()


def issue(user, calibration: Calibration, known_contributors: set[int] | None = None,
          known_reviewers: set[int] | None = None) -> Ability:
    """A signatory who neither made the calibration what it is nor reviewed it signs its certificate."""
    if calibration.status != Calibration.Status.ACCEPTED:
        return Ability(False, "Only a calibration accepted in review can be issued.")
    if not (signing := sign(user)):
        return signing
    if user.pk in (known_contributors if known_contributors is not None else contributors(calibration)):
        return refused("You measured, reduced or changed this calibration; another signatory must sign it.")
    if user.pk in (known_reviewers if known_reviewers is not None else reviewers(calibration)):
        return refused("You reviewed this calibration (accepted it, or decided on its model check); another "
                       "signatory must sign it.")
    return ALLOWED


def amend(user, certificate) -> Ability:
    """An administrative amendment: signed by someone who neither made the calibration what it is, nor
    accepted it, nor changed since its issue the camera or customer records the amendment will state."""
    if not (signing := sign(user)):
        return signing
    calibration = certificate.calibration
    if user.pk in contributors(calibration) or user.pk in reviewers(calibration):
        return refused("You measured, reduced, changed or reviewed this calibration; another signatory must sign "
                       "its amendment.")
    camera = calibration.camera
    for history, pk in ((type(camera).history, camera.pk), (type(camera.customer).history, camera.customer_id)):
        if history.filter(id=pk, history_user=user, history_change_reason=EDITED,
                          history_date__gt=certificate.issued_at).exists():
            return refused("You changed the camera or customer records this amendment states; another signatory "
                           "must sign it.")
    if certificate.superseded_at is not None:
        return Ability(False, f"Revision {certificate.revision} is already superseded; amend the current one.")
    if (open_ := open_revision(certificate)) is not None:
        return refused(f"Calibration #{open_.pk} is correcting {certificate.number}: its certificate will be "
                       "the next revision.")
    return ALLOWED


def open_revision(certificate):
    """The calibration's open revision (not yet issued), if any: one correction at a time. Asked once per
    certificate object (the page's amend and revise abilities both ask)."""
    if "_open_revision" not in certificate.__dict__:
        certificate._open_revision = (Calibration.objects.filter(revises=certificate.calibration_id)
                                      .exclude(status=Calibration.Status.ISSUED).first())
    return certificate._open_revision


def revise(user, certificate) -> Ability:
    """Open a revision of the certificate's calibration to correct its results (a technician or signatory)."""
    if not (role := may(user, "revise")):
        return role
    if certificate.superseded_at is not None:
        return Ability(False, f"Revision {certificate.revision} is already superseded; amend the current one.")
    if (open_ := open_revision(certificate)) is not None:
        return refused(f"Calibration #{open_.pk} already corrects {certificate.number}: finish it, or send it "
                       "back, before another correction.")
    return ALLOWED


def for_calibration(user, calibration: Calibration, current_certificate=None) -> dict[str, Ability]:
    """Every action of the calibration's page."""
    measured_by = contributors(calibration)  # once for the three abilities that ask
    return {
        "change": change_calibration(user, calibration),
        "submit": submit(user, calibration),
        "review": review(user, calibration, measured_by),
        "issue": issue(user, calibration, measured_by),
        "decide": decide_model_check(user, calibration, measured_by),
        "request_decision": request_decision(user, calibration),
        "amend": amend(user, current_certificate) if current_certificate is not None else Ability(False),
        "revise": revise(user, current_certificate) if current_certificate is not None else Ability(False),
        "reverify": may(user, "reverify"),
    }
