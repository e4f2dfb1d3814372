"""Controls by permission: every role walks every page it may open, and no visible button, link in the
navigation or form leads to a 403. Buttons that are not allowed are not shown; where the reason is one
the user can act on, the page says it."""

from html.parser import HTMLParser

import pytest
from django.test import Client

from accounts.roles import AUDITOR, CUSTOMER, LAB_ADMIN, REVIEWER, SIGNATORY, TECHNICIAN
from calibration import services as lab
from calibration.models import Calibration
from reports import services
from reports.models import CustomerMembership
from tests.factories import (
    PASSWORD,
    SEED,
    accepted,
    decided,
    lab_configuration,
    make_user,
    module_world,
    new_calibration,
    rolled_back,
)

ROLES = (TECHNICIAN, REVIEWER, SIGNATORY, LAB_ADMIN, AUDITOR, CUSTOMER, "Technician and reviewer")
LOG_OUT = "/accounts/logout/"


class Controls(HTMLParser):
    """The page's forms (method, action) and the links a person would take for actions: buttons and the
    navigation's links."""

    def __init__(self):
        super().__init__()
        self.forms, self.links, self._nav = [], [], 0

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "nav" and "breadcrumbs" not in (attrs.get("class") or ""):
            self._nav += 1
        if tag == "form":
            self.forms.append(((attrs.get("method") or "get").lower(), attrs.get("action") or ""))
        if tag == "a" and attrs.get("href", "").startswith("/") and (
                self._nav or "button" in (attrs.get("class") or "").split()):
            self.links.append(attrs["href"])

    def handle_endtag(self, tag):
        if tag == "nav" and self._nav:
            self._nav -= 1


@pytest.fixture(scope="module")
def world(django_db_setup, django_db_blocker, tmp_path_factory):
    """Calibrations in every state, users of every role; built once, rolled back at the end."""
    media = tmp_path_factory.mktemp("media")
    with module_world(django_db_blocker, media):
        people = {"tech": make_user("tech", TECHNICIAN), "reviewer": make_user("reviewer", REVIEWER),
                  "signatory": make_user("signatory", SIGNATORY), "both": make_user("both", TECHNICIAN, REVIEWER)}
        configuration = lab_configuration(SEED)
        states = {}
        for serial, state in (("C-1", "in_progress"), ("C-2", "submitted"), ("C-3", "accepted"),
                              ("C-4", "issued"), ("C-5", "empty")):
            calibration = new_calibration(configuration, SEED, people["tech"], serial=serial, fiducials=True,
                                          upload=state != "empty")
            if state == "submitted":  # "both" reduced its plate again: they may not review it
                lab.plate_reduce(plate=calibration.plates.get(), user=people["both"])
                decided(calibration, people)
                services.calibration_submit(calibration=calibration, user=people["tech"])
            elif state in ("accepted", "issued"):
                accepted(calibration, people)
            if state == "issued":
                services.certificate_issue(calibration=calibration, user=people["signatory"], password=PASSWORD)
            states[state] = Calibration.objects.get(pk=calibration.pk)
        users = {TECHNICIAN: people["tech"], REVIEWER: people["reviewer"], SIGNATORY: people["signatory"],
                 LAB_ADMIN: make_user("labadmin", LAB_ADMIN), AUDITOR: make_user("auditor", AUDITOR),
                 CUSTOMER: make_user("client", CUSTOMER),
                 "Technician and reviewer": people["both"]}
        CustomerMembership.objects.create(user=users[CUSTOMER], customer=states["issued"].camera.customer)
        yield {"users": users, "states": states, "media": media}


@pytest.fixture
def media_root(settings, world):
    settings.MEDIA_ROOT = world["media"]
    return world["media"]


def pages(world) -> list[str]:
    calibration = world["states"]["issued"]
    camera, customer = calibration.camera, calibration.camera.customer
    urls = ["/", "/dashboard/", "/customers/", "/cameras/", "/calibrators/", "/calibrations/", "/audit/",
            customer.get_absolute_url(), camera.get_absolute_url(),
            calibration.configuration.calibrator.get_absolute_url(), "/portal/", f"/portal/cameras/{camera.pk}/"]
    for state in world["states"].values():
        urls.append(state.get_absolute_url())
        urls += [plate.get_absolute_url() for plate in state.plates.all()]
    return urls


def answer(client, method, url):
    """The status of a request, in a savepoint rolled back afterwards (a post may change the world)."""
    with rolled_back():
        response = client.post(url, {}) if method == "post" else client.get(url)
    return response.status_code


@pytest.mark.parametrize("role", ROLES)
def test_no_visible_control_leads_to_a_403(db, world, role):
    client = Client()
    client.force_login(world["users"][role])
    walked, tried = 0, set()
    for url in pages(world):
        response = client.get(url, follow=True)
        if response.status_code != 200:
            continue  # a page this role may not open: none of its controls is visible to them
        walked += 1
        controls = Controls()
        controls.feed(response.content.decode())
        for method, action in controls.forms:
            if action and action != LOG_OUT and (method, action) not in tried:
                tried.add((method, action))
                assert answer(client, method, action) != 403, (role, url, method, action)
        for link in controls.links:
            if link != LOG_OUT and ("get", link) not in tried:  # the navigation's links, once
                tried.add(("get", link))
                assert answer(client, "get", link) != 403, (role, url, link)
    assert walked >= (3 if role == CUSTOMER else 12), (role, walked)


def page(client, url) -> str:
    return client.get(url).content.decode()


def test_buttons_follow_the_abilities_and_say_why_when_the_user_can_act(db, world):
    states, users = world["states"], world["users"]
    technician, reviewer, both, auditor = (Client() for _ in range(4))
    technician.force_login(users[TECHNICIAN])
    reviewer.force_login(users[REVIEWER])
    both.force_login(users["Technician and reviewer"])
    auditor.force_login(users[AUDITOR])

    in_progress = page(technician, states["in_progress"].get_absolute_url())
    assert "Submit for review" in in_progress and "Add plate" in in_progress and ">Edit<" in in_progress
    assert "Accept" not in in_progress and "Issue certificate" not in in_progress
    assert "Every plate needs a reduction" in page(technician, states["empty"].get_absolute_url())
    # the auditor reads: no Edit, Submit, Add plate, Upload, Reduce again
    for url in (states["in_progress"].get_absolute_url(), states["in_progress"].plates.get().get_absolute_url()):
        text = page(auditor, url)
        for control in (">Edit<", "Submit for review", "Add plate", "Upload and reduce", "Reduce again"):
            assert control not in text, (url, control)
    # a frozen plate shows why, not its forms
    frozen = page(technician, states["submitted"].plates.get().get_absolute_url())
    assert "Upload and reduce" not in frozen and "Reduce again" not in frozen
    assert "is submitted for review: its plates and records no longer change unless a reviewer sends it back" in frozen
    # the reviewer reviews; one who reduced its plates is told why not, and sees no review form
    submitted = states["submitted"].get_absolute_url()
    assert "Send back" in page(reviewer, submitted)
    text = page(both, submitted)
    assert "Send back" not in text
    assert "You measured, reduced or changed this calibration; another reviewer must review it." in text
    nav = page(technician, "/dashboard/")
    assert 'href="/audit/"' not in nav and 'href="/audit/"' in page(auditor, "/dashboard/")


def test_each_role_finds_its_work_on_the_dashboard(db, world):
    states, users = world["states"], world["users"]

    def queue(role):
        client = Client()
        client.force_login(users[role])
        response = client.get("/dashboard/")
        return response.context["queues"], response.content.decode()

    found, html = queue(REVIEWER)
    assert [c.pk for c in found["to_review"]] == [states["submitted"].pk]
    assert "Awaiting your review" in html and 'title="waiting for you">1<' in html  # the count in the navigation
    found, html = queue("Technician and reviewer")  # reduced its plate: not theirs to review
    assert found["to_review"] == [] and found["not_yours_to_review"] == 1 and "needs another reviewer" in html
    found, html = queue(SIGNATORY)
    assert [c.pk for c in found["to_sign"]] == [states["accepted"].pk] and "Ready to sign" in html
    found, html = queue(AUDITOR)
    assert found == {} and "Recent events" in html and "re-reduce and compare" in html
    _, html = queue(LAB_ADMIN)
    assert "Staff accounts" in html and "Calibrators" in html
    found, _ = queue(TECHNICIAN)
    assert {c.pk for c in found["in_progress"]} == {states["in_progress"].pk, states["empty"].pk}

