"""Login throttling: after repeated failures the username is locked from that address,
even for the right password, on every login path; the lock is an audit event."""

import datetime
import re

from django.urls import reverse
from django.utils import timezone
from rest_framework.test import APIClient

from accounts.reentry import signing_name
from audit.models import AuditEvent
from tests.factories import PASSWORD, once

LIMIT = 5


def test_the_login_page_locks_after_repeated_failures(client, technician):
    for _ in range(LIMIT):
        client.post(reverse("login"), {"username": "tech", "password": "wrong"})
    response = client.post(reverse("login"), {"username": "tech", "password": PASSWORD})
    assert response.status_code == 429
    assert "Too many failed logins" in response.content.decode()
    assert "_auth_user_id" not in client.session
    assert AuditEvent.objects.filter(kind="lockout", username="tech").exists()
    assert AuditEvent.objects.filter(kind="login_failed").count() >= LIMIT


def test_the_api_token_endpoint_locks_too(technician):
    api = APIClient()
    for _ in range(LIMIT):
        api.post(reverse("api-token"), {"username": "tech", "password": "wrong"}, format="json")
    response = api.post(reverse("api-token"), {"username": "tech", "password": PASSWORD}, format="json")
    assert response.status_code == 429
    assert "token" not in response.content.decode()


def test_the_signing_password_locks_too(client, db, seed_dir):
    from calibration import services as lab
    from equipment.models import Calibrator
    from tests.factories import accepted, make_user, new_calibration

    people = {"tech": make_user("tech", "Technician"), "reviewer": make_user("reviewer", "Reviewer"),
              "signatory": make_user("signatory", "Signatory")}
    configuration = lab.calibrator_configuration_create(
        calibrator=Calibrator.objects.create(name="C", serial="C-1"),
        file=lab.UploadedFile("calibrator.csv", (seed_dir / "calibrator.csv").read_bytes()),
        uncertainties={"expansion_ppm_per_k": 0.0}, calibrated_on=datetime.date(2026, 1, 10),
        calibration_due=datetime.date(2027, 1, 10))  # in calibration on the calibration's date
    calibration = accepted(new_calibration(configuration, seed_dir, people["tech"]), people)
    client.force_login(people["signatory"])
    url = reverse("reports:issue", args=[calibration.pk])
    for _ in range(LIMIT):
        client.post(url, {"password": "wrong", **once()})
    response = client.post(url, {"password": PASSWORD, **once()}, follow=True)
    assert "signing is locked for a while" in response.content.decode()
    calibration.refresh_from_db()
    assert calibration.status == "accepted" and not calibration.certificates.exists()


def test_behind_a_proxy_the_lock_is_per_client_not_for_everyone(client, technician, settings):
    """One TLS proxy: every request's REMOTE_ADDR is the proxy's; the client is in X-Forwarded-For."""
    settings.TRUSTED_PROXY_COUNT = 1
    proxy = {"REMOTE_ADDR": "10.0.0.1"}
    for _ in range(LIMIT):
        client.post(reverse("login"), {"username": "tech", "password": "wrong"},
                    HTTP_X_FORWARDED_FOR="198.51.100.7", **proxy)
    attacker = client.post(reverse("login"), {"username": "tech", "password": PASSWORD},
                           HTTP_X_FORWARDED_FOR="198.51.100.7", **proxy)
    assert attacker.status_code == 429
    office = client.post(reverse("login"), {"username": "tech", "password": PASSWORD},
                         HTTP_X_FORWARDED_FOR="203.0.113.20", **proxy)
    assert office.status_code == 302  # the real technician, from another address, still logs in
    locked = AuditEvent.objects.filter(kind="lockout", username="tech").first()
    assert locked.data["address"] == "198.51.100.7"
    # a client cannot choose its address: entries left of the proxy's are the client's own words
    from common.clients import client_address

    class Request:
        META = {"REMOTE_ADDR": "10.0.0.1", "HTTP_X_FORWARDED_FOR": "1.2.3.4, 198.51.100.7"}

    assert client_address(Request) == "198.51.100.7"


def test_many_failures_from_many_addresses_slow_the_username_down_and_lock_no_one_out(client, technician,
                                                                                     settings):
    """Ten addresses times five wrong passwords once locked the signatory out for 15 minutes, even with the
    right password (issue #29, 8): now an address the account has used still logs in, any other waits a
    delay that doubles with each further failure, and the right password works after it."""
    from axes.models import AccessAttempt

    settings.AXES_USERNAME_FAILURE_LIMIT = 6

    def fail_from(i):
        client.post(reverse("login"), {"username": "tech", "password": "wrong"}, REMOTE_ADDR=f"192.0.2.{i}")

    def log_in_from(address):
        page = client.post(reverse("login"), {"username": "tech", "password": PASSWORD}, REMOTE_ADDR=address)
        logged_in = "_auth_user_id" in client.session
        client.logout()
        return logged_in, page.content.decode()

    assert log_in_from("203.0.113.20")[0]  # the office, an address the account has used
    for i in range(1, 6):  # 5 failures, from 5 addresses: each below the per-address limit of 5
        fail_from(i)
    assert log_in_from("192.0.2.200")[0]  # the right password still works (a success resets nothing here)
    for i in range(6, 10):  # each after the wait the one before set (a guess within it is not even made)
        AccessAttempt.objects.update(attempt_time=timezone.now() - datetime.timedelta(seconds=60))
        fail_from(i)
    # 9 failures of one username: 2^(9 - 6) = 8 s from the newest, for an address it has not used
    waits = []
    for address in ("192.0.2.201", "192.0.2.201", "192.0.2.201"):  # retrying within the wait makes it no longer
        logged_in, page = log_in_from(address)
        assert not logged_in
        found = re.search(r"After 6 failed logins to this account from several addresses, logins from an address "
                          r"it has not used before wait: try again in (\d) s", page)
        waits.append(int(found.group(1)))
    assert 4 <= waits[-1] <= waits[0] <= 8
    assert log_in_from("203.0.113.20")[0] and log_in_from("192.0.2.200")[0]  # addresses it has used: no wait
    api = client.post(reverse("api-token"), {"username": "tech", "password": PASSWORD}, REMOTE_ADDR="192.0.2.202")
    assert api.status_code == 429 and re.search(r"try again in \d s", api.json()["detail"])  # the same words
    AccessAttempt.objects.update(attempt_time=timezone.now() - datetime.timedelta(seconds=9))  # the wait passes
    assert log_in_from("192.0.2.201")[0]  # the refusals were not counted against the address
    locks = AuditEvent.objects.filter(kind="lockout", username="tech",
                                      data__scope="username, from addresses it has not used")
    assert locks.count() == 1


def test_failures_elsewhere_never_lock_a_signed_in_signatory_out_of_signing(client, calibration, people, settings):
    from tests.factories import accepted

    settings.AXES_USERNAME_FAILURE_LIMIT = 3
    accepted(calibration, people)
    for i in range(1, 10):  # an outsider, from nine addresses
        client.post(reverse("login"), {"username": "signatory", "password": "wrong"}, REMOTE_ADDR=f"192.0.2.{i}")
    client.force_login(people["signatory"])
    page = client.post(reverse("reports:issue", args=[calibration.pk]), {"password": PASSWORD, **once()},
                       REMOTE_ADDR="198.51.100.9", follow=True).content.decode()
    assert "Issued certificate" in page


def test_a_right_signing_password_ends_the_count_of_wrong_ones(client, calibration, people):
    """Four typos, then the right password: the count starts again, so one more typo does not lock the
    signatory out for the cool-off (issue #23)."""
    from axes.models import AccessAttempt

    from tests.factories import accepted

    accepted(calibration, people)
    client.force_login(people["signatory"])
    url = reverse("reports:issue", args=[calibration.pk])
    for _ in range(LIMIT - 1):
        client.post(url, {"password": "typo", **once()})
    assert AccessAttempt.objects.filter(username=signing_name("signatory")).exists()
    # a wrong signing password is its own event, not a failed login (issue #22, 11)
    assert AuditEvent.objects.filter(kind="sign_failed", username="signatory").count() == LIMIT - 1
    assert not AuditEvent.objects.filter(kind="login_failed", username="signatory").exists()
    assert "Issued certificate" in client.post(url, {"password": PASSWORD, **once()}, follow=True).content.decode()
    assert not AccessAttempt.objects.filter(username=signing_name("signatory")).exists()


def test_logouts_and_password_changes_are_audit_events(client, technician):
    client.force_login(technician)
    response = client.post(reverse("password_change"), {
        "old_password": PASSWORD, "new_password1": "a-new-passphrase-2026", "new_password2": "a-new-passphrase-2026"})
    assert response.status_code == 302
    changed = AuditEvent.objects.filter(kind="password", username="tech").last()
    assert changed is not None and changed.data == {"usable": True, "created": False}
    assert technician.password not in str(changed.data)
    client.post(reverse("logout"))
    assert AuditEvent.objects.filter(kind="logout", username="tech").exists()


def test_a_refused_attempt_takes_back_one_failure_only_and_a_scripts_address_is_known(client, technician,
                                                                                   settings):
    """An outside tester's two cases: guesses from one address under several user agents (one axes row
    each) were all taken back by one refusal, so guessing never slowed; and an account that logs in only
    through the API's token endpoint had no address axes knew."""
    from accounts.throttling import username_failures

    settings.AXES_USERNAME_FAILURE_LIMIT = 3
    token = client.post(reverse("api-token"), {"username": "tech", "password": PASSWORD}, REMOTE_ADDR="203.0.113.5")
    assert token.status_code == 200  # the script's address, from now on one the account has used
    for agent in ("a", "b", "c"):  # three failures from one address, three user agents (below its lockout)
        client.post(reverse("login"), {"username": "tech", "password": "wrong"}, REMOTE_ADDR="192.0.2.9",
                    HTTP_USER_AGENT=agent)
    before = username_failures("tech")[0]
    assert before == 3
    refused = client.post(reverse("login"), {"username": "tech", "password": "guess"}, REMOTE_ADDR="192.0.2.9",
                          HTTP_USER_AGENT="a")
    assert "wait: try again in" in refused.content.decode()
    assert username_failures("tech")[0] == before  # one counted by axes, one taken back
    again = client.post(reverse("api-token"), {"username": "tech", "password": PASSWORD}, REMOTE_ADDR="203.0.113.5")
    assert again.status_code == 200


def test_the_apis_signing_password_locks_too(calibration, people):
    """The API's issue hands the signing service the same check as the page (accounts/reentry.py): each
    wrong password counted against this address, the fifth locking signing, even with the right one."""
    from axes.models import AccessAttempt

    from tests.factories import accepted

    accepted(calibration, people)
    api = APIClient()
    api.force_authenticate(people["signatory"])
    url = reverse("api-issue", args=[calibration.pk])
    for _ in range(LIMIT - 1):
        assert api.post(url, {"password": "typo"}).status_code == 409
    assert AccessAttempt.objects.get(username=signing_name("signatory")).failures_since_start == LIMIT - 1
    api.post(url, {"password": "typo"})
    response = api.post(url, {"password": PASSWORD})
    assert response.status_code == 409 and "signing is locked for a while" in response.content.decode()
    calibration.refresh_from_db()
    assert calibration.status == "accepted" and not calibration.certificates.exists()


def test_failed_logins_from_the_signatorys_address_never_lock_signing(client, calibration, people):
    """An outside tester's case: five wrong logins for the signatory's username from the signatory's own address
    (anyone behind the same NAT) locked the signed-in signatory out of signing. The signing form counts its own
    failures; the login page its own."""
    from django.test import Client

    from tests.factories import accepted

    accepted(calibration, people)
    stranger = Client()
    for _ in range(LIMIT):
        stranger.post(reverse("login"), {"username": "signatory", "password": "wrong"})
    assert stranger.post(reverse("login"), {"username": "signatory", "password": PASSWORD}).status_code == 429
    client.force_login(people["signatory"])
    issued = client.post(reverse("reports:issue", args=[calibration.pk]), {"password": PASSWORD, **once()},
                         follow=True)
    assert "Issued certificate" in issued.content.decode()
    # five wrong signing passwords lock signing, named so in the log (typed at a calibration that can be issued)
    from tests.factories import new_calibration

    second = accepted(new_calibration(calibration.configuration, user=people["tech"], serial="4712"), people)
    other = Client()
    other.force_login(people["signatory"])
    for _ in range(LIMIT):
        other.post(reverse("reports:issue", args=[second.pk]), {"password": "typo", **once()})
    lock = AuditEvent.objects.filter(kind="lockout", username="signatory").order_by("-id").first()
    assert lock.data["scope"] == "signing"


def test_a_password_typed_at_a_calibration_that_cannot_be_issued_is_never_counted(client, calibration, people):
    """The calibration is issued already: whatever is typed, the page says why it cannot be issued, and no
    wrong password is counted (it once said "the password is not right" and counted it)."""
    from axes.models import AccessAttempt

    from tests.factories import issue

    issue(calibration, people)
    client.force_login(people["signatory"])
    url = reverse("reports:issue", args=[calibration.pk])
    for _ in range(LIMIT + 1):
        page = client.post(url, {"password": "typo", **once()}, follow=True).content.decode()
        assert "Only a calibration accepted in review can be issued." in page
        assert "password is not right" not in page
    assert not AccessAttempt.objects.filter(username=signing_name("signatory")).exists()
    assert not AuditEvent.objects.filter(kind="sign_failed", username="signatory").exists()
