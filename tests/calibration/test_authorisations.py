"""Staff authorisation (ISO/IEC 17025 6.2.5, 6.2.6): the work a person is authorised for, from and to dates,
granted by another lab administrator and audited; a role without an authorisation in force submits, reviews
and signs nothing; administrators neither authorise themselves nor leave the laboratory without one."""

import datetime

import pytest
from django.contrib.auth.models import Group, User
from django.core.exceptions import ValidationError
from django.db import IntegrityError, transaction
from django.urls import reverse
from django.utils import timezone

from accounts import services as staff
from accounts.models import Authorisation
from accounts.roles import LAB_ADMIN, REVIEWER, SIGNATORY, TECHNICIAN
from audit.models import AuditEvent
from reports import abilities, services
from tests.factories import PASSWORD, accepted, decided, make_user

TODAY = timezone.localdate()


@pytest.fixture(autouse=True)
def today():
    """The day each test runs on (a run that crosses midnight must not compare against the day it started)."""
    global TODAY
    TODAY = timezone.localdate()
DAY = datetime.timedelta(days=1)


def bare(name: str, *roles: str) -> User:
    """An account holding roles but no authorisation (as a role given outside the services would be)."""
    user = User.objects.create_user(name, password=PASSWORD)
    user.groups.add(*(Group.objects.get_or_create(name=role)[0] for role in roles))
    return user


@pytest.fixture
def admin(db):
    return make_user("labadmin", LAB_ADMIN)


def granted(account, work, valid_from, valid_until=None, *, by) -> Authorisation:
    """A grant by ``by``, confirmed by the site's superuser (four eyes, tests/calibration/test_four_eyes_grants)."""
    record = staff.authorisation_grant(account=account, work=work, valid_from=valid_from, valid_until=valid_until,
                                     user=by)
    site = User.objects.filter(username="site").first() or User.objects.create_superuser("site", password=PASSWORD)
    return staff.authorisation_confirm(authorisation=record, user=site)


@pytest.mark.parametrize("period", ["none", "expired", "revoked today", "from tomorrow"])
def test_a_signatory_without_an_authorisation_in_force_on_the_day_signs_nothing(calibration, people, admin,
                                                                                period):
    signer = bare("newsig", SIGNATORY)
    if period == "expired":  # granted a month ago (a grant starts on its day or later: made as it was then)
        Authorisation.objects.create(user=signer, work="sign", valid_from=TODAY - 30 * DAY, valid_until=TODAY - DAY,
                                     granted_by=admin)
    elif period == "revoked today":
        record = granted(signer, "sign", TODAY, by=admin)
        staff.authorisation_revoke(authorisation=record, user=admin)
    elif period == "from tomorrow":
        granted(signer, "sign", TODAY + DAY, by=admin)
    accepted(calibration, people)
    with pytest.raises(services.WorkflowError, match=f"You are not authorised to sign certificates on {TODAY}"):
        services.certificate_issue(calibration=calibration, user=signer, password=PASSWORD)
    calibration.refresh_from_db()
    assert calibration.status == "accepted" and not calibration.certificates.exists()
    granted(signer, "sign", TODAY, TODAY, by=admin)
    assert services.certificate_issue(calibration=calibration, user=signer, password=PASSWORD).revision == 0


def test_review_and_submission_need_their_authorisations_too(calibration, people, admin):
    technician, reviewer = bare("tech2", TECHNICIAN), bare("rev2", REVIEWER)
    decided(calibration, people)
    assert "not authorised to measure, reduce and submit" in abilities.submit(technician, calibration).reason
    calibration = services.calibration_submit(calibration=calibration, user=people["tech"])
    refusal = abilities.review(reviewer, calibration)
    assert not refusal and refusal.actionable and "not authorised to review calibrations" in refusal.reason
    with pytest.raises(services.WorkflowError, match="not authorised to review"):
        services.calibration_review(calibration=calibration, user=reviewer, accept=True)
    granted(reviewer, "review", TODAY, by=admin)
    services.calibration_review(calibration=calibration, user=reviewer, accept=True)


def test_nobody_authorises_themselves_and_only_an_administrator_authorises(admin, people):
    with pytest.raises(staff.AccountRefused, match="Nobody authorises themselves"):
        staff.authorisation_grant(account=admin, work="sign", valid_from=TODAY, user=admin)
    with pytest.raises(staff.AccountRefused, match="Only a lab administrator"):
        staff.authorisation_grant(account=people["tech"], work="sign", valid_from=TODAY, user=people["reviewer"])
    with pytest.raises(IntegrityError), transaction.atomic():  # and the database refuses it too
        Authorisation.objects.create(user=admin, work="sign", valid_from=TODAY, granted_by=admin)
    assert not Authorisation.objects.filter(user=admin, work="sign").exists()


def test_roles_given_and_taken_on_the_staff_page_authorise_and_revoke_their_work_audited(admin, people):
    tech = people["tech"]
    staff.account_update(account=tech, roles=(TECHNICIAN, SIGNATORY), active=True, user=admin)
    record = Authorisation.objects.get(user=tech, work="sign")
    assert (record.valid_from, record.granted_by, record.revoked_on) == (TODAY, admin, None)
    staff.account_update(account=tech, roles=(TECHNICIAN,), active=True, user=admin)
    record.refresh_from_db()
    assert (record.revoked_on, record.revoked_by) == (TODAY, admin)
    assert not Authorisation.objects.filter(pk=record.pk).in_force(TODAY).exists()
    assert record.history.count() == 2  # created, then revoked: nothing silently changed
    record = staff.authorisation_grant(account=tech, work="review", valid_from=TODAY, valid_until=TODAY + 90 * DAY,
                                     user=admin)
    event = AuditEvent.objects.order_by("-id").first()
    assert event.data == {"action": "authorised", "username": "tech", "work": "review", "valid_from": str(TODAY),
                          "valid_until": str(TODAY + 90 * DAY), "awaiting_confirmation": True}
    assert event.username == "labadmin"
    holds = Authorisation.objects.filter(pk=record.pk).in_force
    assert not holds(TODAY).exists()  # until a second administrator confirms it
    record = staff.authorisation_confirm(authorisation=record, user=make_user("otheradmin", LAB_ADMIN))
    assert holds(TODAY + 90 * DAY).exists() and not holds(TODAY + 91 * DAY).exists()


def test_two_administrators_cannot_remove_each_other_and_leave_none(admin, db):
    other = make_user("otheradmin", LAB_ADMIN)
    # both opened the staff page; the first removes the second's role ...
    staff.account_update(account=other, roles=(), active=True, user=admin)
    # ... and the second's request, served after it, is refused: they are no longer an administrator
    with pytest.raises(staff.AccountRefused, match="no longer an active lab administrator"):
        staff.account_update(account=admin, roles=(), active=True, user=other)
    assert admin.groups.filter(name=LAB_ADMIN).exists()
    root = User.objects.create_superuser("root", password=PASSWORD)
    with pytest.raises(staff.AccountRefused, match="without an active lab administrator"):
        staff.account_update(account=admin, roles=(), active=True, user=root)
    assert admin.groups.filter(name=LAB_ADMIN).exists() and User.objects.get(pk=admin.pk).is_active


def test_the_staff_page_lists_grants_and_revokes_authorisations(admin, people, client):
    client.force_login(admin)
    page = client.get(reverse("calibration:staff")).content.decode()
    assert 'id="authorisations"' in page and "Sign certificates" in page
    response = client.post(reverse("calibration:authorisation-new"), {
        "account": people["reviewer"].pk, "work": "sign", "valid_from": TODAY.isoformat(),
        "valid_until": (TODAY - DAY).isoformat()})
    assert response.status_code == 400 and "The last day is before the first." in response.content.decode()
    response = client.post(reverse("calibration:authorisation-new"), {
        "account": admin.pk, "work": "sign", "valid_from": TODAY.isoformat()})
    assert response.status_code == 400 and "Nobody authorises themselves" in response.content.decode()
    response = client.post(reverse("calibration:authorisation-new"), {
        "account": people["reviewer"].pk, "work": "sign", "valid_from": TODAY.isoformat()})
    assert response.status_code == 302
    record = Authorisation.objects.get(user=people["reviewer"], work="sign")
    assert record.granted_by == admin and record.awaiting_confirmation
    client.post(reverse("calibration:authorisation-revoke", args=[record.pk]))
    record.refresh_from_db()
    assert record.revoked_on == TODAY
    client.force_login(people["tech"])
    assert client.post(reverse("calibration:authorisation-new"), {}).status_code == 403


def test_an_authorisation_is_not_backdated(client, admin):
    """Granted today from 2020, it would make past work look authorised (issue #29, 5)."""
    signer = bare("newsig", SIGNATORY)
    with pytest.raises(ValidationError, match="starts on the day it is granted or later"):
        staff.authorisation_grant(account=signer, work="sign", valid_from=datetime.date(2020, 1, 1), user=admin)
    client.force_login(admin)
    page = client.post(reverse("calibration:authorisation-new"), {
        "account": signer.pk, "work": "sign", "valid_from": "2020-01-01"})
    assert page.status_code == 400 and "starts on the day it is granted or later" in page.content.decode()
    assert not Authorisation.objects.filter(user=signer).exists()


def test_a_staff_row_saved_as_it_was_writes_nothing(admin, people, client):
    """#31, 1 (an outside tester): "Save" on an unchanged staff row said "Saved", recorded an event whose
    before and after were the same, and added history rows."""
    from accounts.models import StaffProfile

    tech = people["tech"]
    StaffProfile.objects.update_or_create(user=tech, defaults={"title": "Technician"})
    client.force_login(admin)
    events, histories = AuditEvent.objects.count(), User.history.count()  # the user's history (calibration/models)
    grants = Authorisation.objects.count()
    response = client.post(reverse("calibration:staff-edit", args=[tech.pk]),
                           {"roles": [TECHNICIAN], "active": "on", "title": " Technician "}, follow=True)
    assert [str(m) for m in response.context["messages"]] == ["Nothing changed: the account tech is as it was."]
    assert AuditEvent.objects.count() == events and Authorisation.objects.count() == grants
    assert User.history.count() == histories
    # a real change still saves, with its event
    response = client.post(reverse("calibration:staff-edit", args=[tech.pk]),
                           {"roles": [TECHNICIAN], "active": "on", "title": "Senior technician"}, follow=True)
    assert [str(m) for m in response.context["messages"]] == ["Saved the account tech."]
    assert AuditEvent.objects.filter(data__action="account changed").count() >= 1
