"""Every URL pattern of the project, for every role and for an anonymous visitor.

The patterns are read from the URL resolver, so a new page cannot escape this
test: a name missing from ``ACCESS`` fails it. ``ACCESS`` is the policy, one
line per URL name: the method tried, the roles allowed, and the kind of page:

    page     staff pages: anonymous -> login page (302), not allowed -> 403
    api      the JSON API: anonymous -> 401, not allowed -> 403
    cert     certificates in the API: staff see all; a customer only their own (others 404)
    portal   the customers' portal: a customer sees their own (others 404); staff -> 404
    public   anyone
    admin    Django's admin: only accounts with is_staff, which no role has

Objects belong to two customers: the customer user's own, and another's.
Staff are tried on the other customer's objects; the customer on both.
"""

import pytest
from django.contrib.auth.models import User
from django.urls import URLPattern, URLResolver, get_resolver, reverse
from rest_framework.test import APIClient

from calibration import services as lab
from reports import services
from reports.models import CustomerMembership
from tests.factories import (
    PASSWORD,
    SEED,
    a_comparator,
    accepted,
    lab_configuration,
    make_user,
    module_world,
    new_calibration,
)

TECH, REVIEWER, SIGNATORY, ADMIN, AUDITOR = "Technician", "Reviewer", "Signatory", "Lab administrator", "Auditor"
STAFF = (TECH, REVIEWER, SIGNATORY, ADMIN, AUDITOR)
ROLES = (*STAFF, "Customer", None)  # None: anonymous

ACCESS = {
    # name: (method, allowed roles, kind)
    "home": ("get", STAFF, "page"),
    "dashboard": ("get", STAFF, "page"),
    "calibration:customers": ("get", STAFF, "page"),
    "calibration:customer": ("get", STAFF, "page"),
    "calibration:customer-new": ("get", (TECH,), "page"),
    "calibration:customer-edit": ("get", (TECH,), "page"),
    "calibration:cameras": ("get", STAFF, "page"),
    "calibration:camera": ("get", STAFF, "page"),
    "calibration:camera-new": ("get", (TECH,), "page"),
    "calibration:camera-edit": ("get", (TECH,), "page"),
    "calibration:calibrators": ("get", STAFF, "page"),
    "calibration:calibrator": ("get", STAFF, "page"),
    "calibration:calibrator-new": ("get", (ADMIN,), "page"),
    "calibration:calibrator-edit": ("get", (ADMIN,), "page"),
    "calibration:configuration-new": ("post", (ADMIN,), "page"),
    "calibration:configuration-certificate": ("get", STAFF, "page"),
    "calibration:equipment": ("get", STAFF, "page"),
    "calibration:equipment-new": ("get", (ADMIN,), "page"),
    "calibration:equipment-item": ("get", STAFF, "page"),
    "calibration:equipment-edit": ("get", (ADMIN,), "page"),
    "calibration:equipment-certificate-new": ("post", (ADMIN,), "page"),
    "calibration:equipment-certificate-file": ("get", STAFF, "page"),
    "calibration:calibrations": ("get", STAFF, "page"),
    "calibration:calibration": ("get", STAFF, "page"),
    "calibration:calibration-new": ("get", (TECH,), "page"),
    "calibration:calibration-edit": ("get", (TECH,), "page"),
    "calibration:plate-new": ("post", (TECH,), "page"),
    "calibration:plate": ("get", STAFF, "page"),
    "calibration:plate-upload": ("post", (TECH,), "page"),
    "calibration:plate-reduce": ("post", (TECH,), "page"),
    "calibration:received-file": ("get", STAFF, "page"),
    "calibration:staff": ("get", (ADMIN,), "page"),
    "calibration:staff-edit": ("post", (ADMIN,), "page"),
    "calibration:authorisation-new": ("post", (ADMIN,), "page"),
    "calibration:authorisation-revoke": ("post", (ADMIN,), "page"),
    "calibration:authorisation-confirm": ("post", (ADMIN,), "page"),
    "calibration:specification": ("get", (TECH,), "page"),
    "audit:events": ("get", (AUDITOR, ADMIN), "page"),
    "audit:events-csv": ("get", (AUDITOR, ADMIN), "page"),
    "audit:timeline": ("get", (AUDITOR, ADMIN), "page"),
    "reports:submit": ("post", (TECH,), "page"),
    "reports:review": ("post", (REVIEWER,), "page"),
    "reports:issue": ("post", (SIGNATORY,), "page"),
    "reports:model-check": ("post", (REVIEWER,), "page"),
    "reports:model-check-request": ("post", (TECH,), "page"),
    "reports:amend": ("post", (SIGNATORY,), "page"),
    "reports:revise": ("post", (TECH, SIGNATORY), "page"),
    "reports:preview": ("get", STAFF, "page"),
    "reports:pdf": ("get", STAFF, "page"),
    "reports:camera-model": ("get", STAFF, "page"),
    "reports:reverify": ("post", (AUDITOR, ADMIN), "page"),
    "reports:invite": ("get", (ADMIN,), "page"),
    "reports:portal": ("get", ("Customer",), "portal"),
    "reports:portal-camera": ("get", ("Customer",), "portal"),
    "reports:portal-pdf": ("get", ("Customer",), "portal"),
    "reports:portal-camera-model": ("get", ("Customer",), "portal"),
    "reports:verify": ("get", ROLES, "public"),
    "reports:verify-number": ("get", ROLES, "public"),
    "reports:dcc-reftypes": ("get", ROLES, "public"),
    "login": ("get", ROLES, "public"),
    "password_change": ("get", (*STAFF, "Customer"), "page"),
    "logout": ("post", ROLES, "public"),
    "invitation": ("post", ROLES, "public"),
    "password_reset_confirm": ("get", ROLES, "public"),
    "api-token": ("post", ROLES, "public"),
    "healthz": ("get", ROLES, "public"),
    "api-schema": ("get", STAFF, "api"),
    "api-docs": ("get", STAFF, "api"),
    "api-customers": ("get", STAFF, "api"),
    "api-customer": ("get", STAFF, "api"),
    "api-cameras": ("get", STAFF, "api"),
    "api-camera": ("get", STAFF, "api"),
    "api-calibrators": ("get", STAFF, "api"),
    "api-calibrator": ("get", STAFF, "api"),
    "api-calibrator-configurations": ("post", (ADMIN,), "api"),
    "api-calibrations": ("get", STAFF, "api"),
    "api-calibration": ("get", STAFF, "api"),
    "api-plates": ("get", STAFF, "api"),
    "api-calibration-certified": ("get", STAFF, "api"),
    "api-plate": ("get", STAFF, "api"),
    "api-plate-reduction": ("get", STAFF, "api"),
    "api-plate-rtables": ("post", (TECH,), "api"),
    "api-submit": ("post", (TECH,), "api"),
    "api-review": ("post", (REVIEWER,), "api"),
    "api-issue": ("post", (SIGNATORY,), "api"),
    "api-model-check-decision": ("post", (REVIEWER,), "api"),
    "api-amendments": ("post", (TECH, SIGNATORY), "api"),
    "api-certificates": ("get", (*STAFF, "Customer"), "cert"),
    "api-certificate": ("get", (*STAFF, "Customer"), "cert"),
    "api-certificate-pdf": ("get", (*STAFF, "Customer"), "cert"),
    "api-certificate-dcc": ("get", (*STAFF, "Customer"), "cert"),
    "api-certificate-camera-model": ("get", (*STAFF, "Customer"), "cert"),
    "admin": ("get", (), "admin"),
}
# writes through the API lists, tried with POST as well as GET
API_WRITES = {"api-customers": (TECH,), "api-cameras": (TECH,), "api-calibrators": (ADMIN,),
              "api-calibrations": (TECH,), "api-plates": (TECH,)}
OBJECT_OF = {
    "customer": ("customer", "customer-edit", "invite", "api-customer"),
    "camera": ("camera", "camera-edit", "portal-camera", "api-camera"),
    "calibrator": ("calibrator", "calibrator-edit", "configuration-new", "api-calibrator",
                   "api-calibrator-configurations"),
    "equipment": ("equipment-item", "equipment-edit", "equipment-certificate-new"),
    "calibration": ("calibration", "calibration-edit", "specification", "plate-new", "submit", "review", "issue",
                    "model-check", "model-check-request", "preview", "api-calibration", "api-plates",
                    "api-calibration-certified", "api-submit", "api-review", "api-issue", "api-model-check-decision",
                    "timeline"),
    "plate": ("plate", "plate-upload", "plate-reduce", "api-plate", "api-plate-rtables", "api-plate-reduction"),
}


def url_names():
    def walk(patterns, namespace=None):
        for pattern in patterns:
            if isinstance(pattern, URLResolver):
                if str(pattern.pattern).startswith("admin/"):
                    yield "admin"
                    continue
                inner = pattern.namespace or namespace
                yield from walk(pattern.url_patterns, inner)
            elif isinstance(pattern, URLPattern):
                yield f"{namespace}:{pattern.name}" if namespace else pattern.name

    return sorted(set(walk(get_resolver().url_patterns)))


@pytest.fixture(scope="module")
def world(django_db_setup, django_db_blocker, tmp_path_factory):
    """Two customers, each with an issued calibration; users of every role.

    Built once for the module, in a transaction rolled back at its end; each test runs in a
    savepoint inside it (its changes roll back), with the world's stored files."""
    media = tmp_path_factory.mktemp("media")
    with module_world(django_db_blocker, media):
        people = {"tech": make_user("tech", TECH), "reviewer": make_user("reviewer", REVIEWER),
                  "signatory": make_user("signatory", SIGNATORY)}
        configuration = lab_configuration(SEED)
        mine = new_calibration(configuration, SEED, people["tech"], customer_name="Own Survey", serial="OWN-1",
                               fiducials=True)
        theirs = new_calibration(configuration, SEED, people["tech"], customer_name="Other Survey",
                                 serial="OTH-1", fiducials=True)
        comparator = a_comparator()
        for calibration in (mine, theirs):  # a format, so that the certificates give camera models
            lab.record_update(obj=calibration.camera, fields={"format": "230 x 230 mm"}, user=people["tech"])
            lab.record_update(obj=calibration, fields={"comparator": comparator}, user=people["tech"])
        certificates = {}
        for key, calibration in (("own", mine), ("other", theirs)):
            certificates[key] = services.certificate_issue(calibration=accepted(calibration, people),
                                                           user=people["signatory"], password=PASSWORD)
        users = {TECH: people["tech"], REVIEWER: people["reviewer"], SIGNATORY: people["signatory"],
                 ADMIN: make_user("labadmin", ADMIN), AUDITOR: make_user("auditor", AUDITOR),
                 "Customer": make_user("client", "Customer")}
        CustomerMembership.objects.create(user=users["Customer"], customer=mine.camera.customer)
        yield {"users": users, "own": certificates["own"], "other": certificates["other"], "media": media}


@pytest.fixture
def media_root(settings, world):
    """The world's stored files (tests/conftest.py gives other tests a folder of their own)."""
    settings.MEDIA_ROOT = world["media"]
    return world["media"]


def concrete_url(name, certificate):
    calibration = certificate.calibration
    objects = {"customer": calibration.camera.customer, "camera": calibration.camera,
               "calibrator": calibration.configuration.calibrator, "calibration": calibration,
               "plate": calibration.plates.get(), "equipment": calibration.comparator}
    short = name.split(":")[-1]
    if name == "admin":
        return "/admin/"
    if short == "staff-edit":
        return reverse(name, args=[User.objects.get(username="tech").pk])
    if short == "received-file":
        rtable = calibration.plates.get().rtables.first()
        return reverse(name, args=[rtable.plate_id, "rtable", rtable.pk])
    if short == "configuration-certificate":
        return reverse(name, args=[calibration.configuration.calibrator_id, calibration.configuration_id])
    if short in ("authorisation-revoke", "authorisation-confirm"):
        from accounts.models import Authorisation

        return reverse(name, args=[Authorisation.objects.get(user__username="tech").pk])
    if short == "equipment-certificate-file":
        record = calibration.comparator.certificates.get()
        return reverse(name, args=[calibration.comparator_id, record.pk])
    if short == "timeline":
        return reverse(name, kwargs={"kind": "calibration", "pk": calibration.pk})
    if short == "invitation":
        return reverse(name, kwargs={"uidb64": "MQ"})
    if short == "password_reset_confirm":
        return reverse(name, kwargs={"uidb64": "MQ", "token": "not-a-token"})
    for kind, names in OBJECT_OF.items():
        if short in names:
            return reverse(name, args=[objects[kind].pk])
    if short in ("camera-model", "portal-camera-model", "api-certificate-camera-model"):
        return reverse(name, args=[certificate.number]) + "?format=colmap&pixel_mm=0.012"
    if short in ("pdf", "amend", "revise", "api-amendments", "reverify", "portal-pdf", "verify", "api-certificate",
                 "api-certificate-pdf", "api-certificate-dcc"):
        return reverse(name, args=[certificate.number])
    return reverse(name)


def expected(name, role, method, allowed, kind, owned):
    """The status this role should get; "shown": 200 or a redirect; "ok": any answer of an allowed
    request but 401, 403 and 5xx."""
    if kind == "public":
        return "ok"
    if kind == "admin":
        return 302  # to the admin's own login: no role has is_staff
    if role is None:
        return 401 if kind in ("api", "cert") else 302
    if kind == "portal":
        if role != "Customer":
            return 404
        return 200 if owned or name == "reports:portal" else 404
    if kind == "cert":
        if role == "Customer" and not owned and name != "api-certificates":
            return 404
        return 200
    if role not in allowed:
        if name == "home" and role == "Customer":
            return 302  # to the portal
        return 403
    # a page may redirect an allowed visitor (an issued calibration is no longer edited)
    return "shown" if method == "get" else "ok"


def check(response, want, context):
    got = response.status_code
    if want == "shown":
        assert got in (200, 302), context
    elif want == "ok":
        assert got < 500 and got not in (401, 403), context
    else:
        assert got == want, context


def test_every_url_pattern_is_in_the_policy():
    assert set(url_names()) == set(ACCESS), set(url_names()) ^ set(ACCESS)


@pytest.mark.parametrize("role", ROLES, ids=[r or "anonymous" for r in ROLES])
def test_the_access_matrix(db, world, role):
    user = world["users"].get(role)
    for name in url_names():
        method, allowed, kind = ACCESS[name]
        owners = ("own", "other") if role == "Customer" and kind in ("portal", "cert") else ("other",)
        for owner in owners:
            url = concrete_url(name, world[owner])
            client = APIClient() if kind in ("api", "cert") or name.startswith("api-") else None
            if client is None:
                from django.test import Client

                client = Client()
            if user is not None:
                client.force_login(user)
            response = getattr(client, method)(url)
            want = expected(name, role, method, allowed, kind, owner == "own")
            check(response, want, (name, role, owner, url, response.status_code))
            if name in API_WRITES:
                response = client.post(url, {})
                want = (401 if role is None else 403) if role not in API_WRITES[name] else "ok"
                check(response, want, (name, "POST", role, response.status_code))


def test_no_role_is_admin_staff(db, world):
    assert not User.objects.filter(is_staff=True).exists()
