"""Four eyes on grants (issue #29, 5): a lab administrator who invites a second administrator account to his own
mailbox gets nothing from it. A new administrator, and every grant of measure, review, sign or administer work,
holds only once a second lab administrator confirms it, one independent of the grantee and the grantor (no line
of invitations between them); a laboratory with one administrator has its grants confirmed by the site's
superuser. Revoking the last authorisation of a kind asks first, and the dashboard then says nobody may do it."""

import pytest
from django.contrib.auth.models import User
from django.core import mail
from django.urls import reverse
from django.utils import timezone

from accounts import services as staff
from accounts.models import Authorisation
from accounts.roles import AUDITOR, LAB_ADMIN, REVIEWER, SIGNATORY, TECHNICIAN
from accounts.selectors import holders
from audit.models import AuditEvent
from calibration.models import Customer
from tests.factories import PASSWORD, make_user

TODAY = timezone.localdate()


@pytest.fixture(autouse=True)
def today():
    """The day each test runs on (a run that crosses midnight must not compare against the day it started)."""
    global TODAY
    TODAY = timezone.localdate()


@pytest.fixture
def site(db):
    return User.objects.create_superuser("site", password=PASSWORD)


@pytest.fixture
def admin(db):
    return make_user("labadmin", LAB_ADMIN)


def invite(client, admin, username, *roles):
    """The staff page's invitation, as the administrator sends it."""
    client.force_login(admin)
    response = client.post(reverse("calibration:staff"), {
        "username": username, "email": f"{username}@example.org", "first_name": username, "last_name": "Puppet",
        "title": "", "roles": list(roles)})
    assert response.status_code == 302, response.content.decode()[:2000]
    return User.objects.get(username=username)


def confirm(client, user, record):
    client.force_login(user)
    return client.post(reverse("calibration:authorisation-confirm", args=[record.pk]), follow=True)


def pending(account, work):
    return Authorisation.objects.get(user=account, work=work, revoked_on__isnull=True)


def test_a_puppet_administrator_grants_its_inviter_nothing_until_the_superuser_confirms(client, admin, site):
    """The outsider's case: the one administrator invites a second administrator account (his own mailbox)
    and has it give him Technician, Reviewer and Signatory."""
    puppet = invite(client, admin, "puppet", LAB_ADMIN)
    assert mail.outbox and pending(puppet, "administer").awaiting_confirmation
    # the puppet logs in: its administrator role does not hold yet
    client.force_login(puppet)
    page = client.get(reverse("home"))
    assert page.status_code == 200 and "await confirmation" in page.content.decode()
    assert client.get(reverse("calibration:staff")).status_code == 403
    with pytest.raises(staff.AccountRefused, match="Only a lab administrator"):
        staff.authorisation_grant(account=admin, work="sign", valid_from=TODAY, user=User.objects.get(pk=puppet.pk))
    # neither the inviter (the grantor) nor the puppet (the grantee) confirms it
    record = pending(puppet, "administer")
    for who in (admin, puppet):
        client.force_login(who)
        assert client.post(reverse("calibration:authorisation-confirm", args=[record.pk])).status_code in (302, 403)
        assert pending(puppet, "administer").awaiting_confirmation
    # the site's superuser confirms: the puppet is now an administrator, and grants its inviter every role
    assert "Confirmed: puppet" in confirm(client, site, record).content.decode()
    puppet = User.objects.get(pk=puppet.pk)
    staff.account_update(account=admin, roles=(LAB_ADMIN, TECHNICIAN, REVIEWER, SIGNATORY), active=True, user=puppet)
    for work in ("reduce", "review", "sign"):
        grant = pending(admin, work)
        assert grant.awaiting_confirmation and grant.granted_by == puppet
        assert not Authorisation.objects.filter(pk=grant.pk).in_force(TODAY).exists()
        # the grantee cannot confirm it, nor the grantor
        for who in (admin, puppet):
            assert staff.confirmation_refused(grant, User.objects.get(pk=who.pk))
            with pytest.raises(staff.AccountRefused):
                staff.authorisation_confirm(authorisation=grant, user=User.objects.get(pk=who.pk))
    # a third administrator in the same line of invitations (invited by the grantee) confirms nothing either
    third = invite(client, admin, "third", LAB_ADMIN)
    staff.authorisation_confirm(authorisation=pending(third, "administer"), user=site)
    third = User.objects.get(pk=third.pk)
    refusal = staff.confirmation_refused(pending(admin, "sign"), third)
    assert "one line of invitations" in refusal
    response = confirm(client, third, pending(admin, "sign"))
    assert "one line of invitations" in response.content.decode() and pending(admin, "sign").awaiting_confirmation
    # one invited by the puppet (the grantor) neither
    fourth = invite(client, puppet, "fourth", LAB_ADMIN)
    staff.authorisation_confirm(authorisation=pending(fourth, "administer"), user=site)
    refusal = staff.confirmation_refused(pending(admin, "sign"), User.objects.get(pk=fourth.pk))
    assert "one line of invitations" in refusal


def test_an_independent_administrator_confirms_and_the_grant_then_holds(client, admin, site):
    independent = invite(client, User.objects.get(pk=site.pk), "independent", LAB_ADMIN)
    # the laboratory has an administrator in force: the superuser's grant of a second one awaits confirmation too
    record = pending(independent, "administer")
    assert record.awaiting_confirmation
    confirm(client, admin, record)
    record.refresh_from_db()
    assert not record.awaiting_confirmation and record.confirmed_by == admin and record.confirmed_at is not None
    event = AuditEvent.objects.filter(data__action="authorisation confirmed").get()
    assert event.username == "labadmin" and event.data["work"] == "administer"
    signer = invite(client, admin, "newsig", SIGNATORY)
    grant = pending(signer, "sign")
    client.force_login(signer)
    assert "awaits a second lab administrator" in client.get(reverse("home")).content.decode()
    client.force_login(independent)
    dashboard = client.get(reverse("home")).content.decode()
    assert 'id="to-confirm"' in dashboard and "newsig: Sign certificates" in dashboard
    confirm(client, independent, grant)
    assert Authorisation.objects.filter(pk=grant.pk).in_force(TODAY).exists()
    client.force_login(signer)
    assert "awaits a second" not in client.get(reverse("home")).content.decode()


def test_the_first_administrator_appointed_by_the_superuser_holds_at_once(client, site, db):
    first = invite(client, site, "first", LAB_ADMIN)
    record = pending(first, "administer")
    assert not record.awaiting_confirmation and record.granted_by == site
    client.force_login(first)
    assert client.get(reverse("calibration:staff")).status_code == 200


def test_the_last_authorisation_of_a_kind_is_revoked_only_when_confirmed(client, admin, site):
    signer = make_user("signer", SIGNATORY)
    make_user("tech", TECHNICIAN), make_user("reviewer", REVIEWER)
    record = Authorisation.objects.get(user=signer, work="sign")
    client.force_login(admin)
    events = AuditEvent.objects.count()
    url = reverse("calibration:authorisation-revoke", args=[record.pk])
    page = client.post(url)
    text = page.content.decode()
    assert page.status_code == 409 and "nobody may sign certificates" in text and 'name="confirm_last"' in text
    record.refresh_from_db()
    assert record.revoked_on is None and AuditEvent.objects.count() == events  # nothing changed
    assert 'id="nobody-may"' not in client.get(reverse("home")).content.decode()
    assert client.post(url, {"confirm_last": "yes"}).status_code == 302
    record.refresh_from_db()
    assert record.revoked_on == TODAY
    dashboard = client.get(reverse("home")).content.decode()
    assert 'id="nobody-may"' in dashboard and "Nobody may sign certificates" in dashboard
    # every staff member sees it
    client.force_login(User.objects.get(username="tech"))
    assert "Nobody may sign certificates" in client.get(reverse("home")).content.decode()


def test_taking_the_last_reviewer_s_role_asks_first(client, admin):
    reviewer = make_user("reviewer", REVIEWER)
    client.force_login(admin)
    url = reverse("calibration:staff-edit", args=[reviewer.pk])
    page = client.post(url, {"roles": [TECHNICIAN], "active": "on", "title": ""})
    assert page.status_code == 409 and "nobody may review calibrations" in page.content.decode()
    assert set(reviewer.groups.values_list("name", flat=True)) == {REVIEWER}
    # the confirmation page posts the same form again, with the confirmation
    assert 'name="roles" value="Technician"' in page.content.decode()
    client.post(url, {"roles": [TECHNICIAN], "active": "on", "title": "", "confirm_last": "yes"})
    assert set(reviewer.groups.values_list("name", flat=True)) == {TECHNICIAN}
    # deactivating the last signatory asks too
    signer = make_user("signatory", SIGNATORY)
    page = client.post(reverse("calibration:staff-edit", args=[signer.pk]), {"roles": [SIGNATORY], "title": ""})
    assert page.status_code == 409 and User.objects.get(pk=signer.pk).is_active


def test_a_grant_awaiting_confirmation_is_withdrawn_not_confirmed_later(client, admin, site):
    signer = invite(client, admin, "newsig", SIGNATORY)
    grant = pending(signer, "sign")
    client.force_login(admin)
    client.post(reverse("calibration:authorisation-revoke", args=[grant.pk]))
    grant.refresh_from_db()
    assert grant.revoked_on == TODAY
    with pytest.raises(staff.AccountRefused, match="awaits no confirmation"):
        staff.authorisation_confirm(authorisation=grant, user=site)
    assert not Authorisation.objects.filter(pk=grant.pk).in_force(TODAY).exists()


def test_roles_awaiting_confirmation_open_nothing_until_confirmed(client, admin, site, issued):
    """An outside tester's case: invited with Technician, Auditor and Signatory, nothing confirmed, the account
    read the audit log, created a customer and opened a revision of an issued certificate."""
    puppet = invite(client, admin, "p1", TECHNICIAN, AUDITOR, SIGNATORY)
    assert {record.work for record in Authorisation.objects.filter(user=puppet, awaiting_confirmation=True)} == {
        "reduce", "audit", "sign"}
    client.force_login(puppet)
    assert "await confirmation" in client.get(reverse("home")).content.decode()
    customers = Customer.objects.count()
    for method, url, data in (("get", reverse("audit:events"), None),
                              ("post", reverse("calibration:customer-new"), {"name": "Puppet Ltd"}),
                              ("post", reverse("reports:revise", args=[issued.number]), {"reason": "a reason"})):
        response = getattr(client, method)(url, data) if data else getattr(client, method)(url)
        assert response.status_code in (302, 403), (url, response.status_code)
        assert response.status_code == 403 or "/login" in response.url
    assert Customer.objects.count() == customers and issued.calibration.revisions.count() == 0
    for record in Authorisation.objects.filter(user=puppet, awaiting_confirmation=True):
        staff.authorisation_confirm(authorisation=record, user=site)
    client.force_login(User.objects.get(pk=puppet.pk))
    assert client.get(reverse("audit:events")).status_code == 200


def test_an_administrator_does_not_revoke_their_own_administration_nor_the_last_one(client, admin, site):
    """An outside tester's case: labadmin revoked his own administer authorisation and left the lab with none."""
    own = Authorisation.objects.get(user=admin, work="administer")
    client.force_login(admin)
    client.post(reverse("calibration:authorisation-revoke", args=[own.pk]))
    own.refresh_from_db()
    assert own.revoked_on is None
    with pytest.raises(staff.AccountRefused, match="without an active lab administrator"):
        staff.authorisation_revoke(authorisation=own, user=site, confirm_last=True)
    own.refresh_from_db()
    assert own.revoked_on is None and holders("administer").filter(pk=admin.pk).exists()


def test_a_withdrawn_or_revoked_grant_leaves_its_role_holding_nothing(client, admin, site, issued):
    """An outside tester's case: labadmin invited an auditor-technician to his own mailbox and withdrew the
    grants awaiting confirmation: the roles then worked, unconfirmed (the audit log, a new calibration)."""
    puppet = invite(client, admin, "pa", AUDITOR, TECHNICIAN)
    client.force_login(admin)
    for record in Authorisation.objects.filter(user=puppet):
        client.post(reverse("calibration:authorisation-revoke", args=[record.pk]))
    assert not Authorisation.objects.filter(user=puppet, revoked_on__isnull=True).exists()
    client.force_login(puppet)
    for url in (reverse("audit:events"), reverse("calibration:calibration-new")):
        assert client.get(url).status_code == 403, url
    # a signatory whose confirmed authorisation is revoked is told so, not given the role's pages
    signer = User.objects.get(username="signatory")
    record = Authorisation.objects.get(user=signer, work="sign")
    staff.authorisation_revoke(authorisation=record, user=admin, confirm_last=True)
    from reports import abilities

    refusal = abilities.sign(User.objects.get(pk=signer.pk))
    assert not refusal and f"You are not authorised to sign certificates on {TODAY}" in refusal.reason


def test_an_administration_ending_today_does_not_end_the_last_lasting_one(client, admin, site):
    """An outside tester's case: an administrator authorised until today revoked labadmin's open-ended
    administration; tomorrow the laboratory had none."""
    second = invite(client, admin, "admin2", LAB_ADMIN)
    client.force_login(admin)
    client.post(reverse("calibration:authorisation-revoke", args=[pending(second, "administer").pk]))
    record = staff.authorisation_grant(account=second, work="administer", valid_from=TODAY, valid_until=TODAY,
                                     user=admin)
    staff.authorisation_confirm(authorisation=record, user=site)
    second = User.objects.get(pk=second.pk)
    own = Authorisation.objects.get(user=admin, work="administer")
    with pytest.raises(staff.AccountRefused, match="without an active lab administrator"):
        staff.authorisation_revoke(authorisation=own, user=second, confirm_last=True)
    own.refresh_from_db()
    assert own.revoked_on is None
