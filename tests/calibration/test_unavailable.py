"""When the database or the file storage fails, requests get a clean 503, and /healthz says what failed."""

from unittest import mock

import pytest
from django.db import OperationalError
from django.urls import reverse

from calibration import api, selectors
from tests.factories import make_user


def failing(*args, **kwargs):
    raise OperationalError("server closed the connection unexpectedly")


@pytest.fixture
def tech(db):
    return make_user("tech", "Technician")


def test_a_lost_database_connection_is_a_503_page(client, tech):
    client.force_login(tech)
    with mock.patch.object(selectors, "customers_list", failing):
        response = client.get(reverse("calibration:customers"))
    assert response.status_code == 503
    assert response["Retry-After"] == "5"
    assert b"The database cannot be reached just now" in response.content


def test_a_lost_database_connection_is_a_503_in_the_api(client, tech):
    client.force_login(tech)
    with mock.patch.object(api.CustomerList, "selector", staticmethod(failing)):
        response = client.get(reverse("api-customers"))
    assert response.status_code == 503
    assert response.json() == {"detail": "The database cannot be reached just now; please try again in a few "
                                         "seconds."}


def test_other_errors_stay_500_on_the_labs_page_in_every_configuration(client, tech, settings, caplog):
    from django.contrib.auth.models import User

    client.raise_request_exception = False
    client.force_login(tech)
    for debug in (False, True):  # production, and make run's DEBUG
        settings.DEBUG = debug
        caplog.clear()
        with mock.patch.object(selectors, "customers_list", side_effect=ZeroDivisionError):
            response = client.get(reverse("calibration:customers"))
        assert response.status_code == 500, debug
        page = response.content.decode()
        assert "Something went wrong" in page and "Traceback" not in page and "SECRET_KEY" not in page, debug
        assert any(r.name == "django.request" and r.exc_info for r in caplog.records), debug  # the traceback, logged
    # a suspicious request keeps its 400, on the lab's page too
    from django.core.exceptions import SuspiciousOperation

    with mock.patch.object(selectors, "customers_list", side_effect=SuspiciousOperation("forged")):
        response = client.get(reverse("calibration:customers"))
    assert response.status_code == 400 and "Something went wrong" in response.content.decode()
    assert "SECRET_KEY" not in response.content.decode()
    # a superuser, and only a superuser, gets Django's debug page with DEBUG on
    client.force_login(User.objects.create_superuser("root", password="x"))
    with mock.patch.object(selectors, "customers_list", side_effect=ZeroDivisionError):
        response = client.get(reverse("calibration:customers"))
    assert response.status_code == 500 and "ZeroDivisionError" in response.content.decode()


def test_healthz(client, db, settings, tmp_path):
    response = client.get("/healthz")
    assert response.status_code == 200
    assert response.json() == {"status": "ok", "database": "ok", "storage": "ok"}
    assert "no-cache" in response["Cache-Control"]
    with mock.patch("config.health.connection.cursor", failing):
        response = client.get("/healthz")
    assert response.status_code == 503 and response["Retry-After"] == "5"
    assert response.json() == {"status": "unavailable", "database": "failed: OperationalError", "storage": "ok"}


def test_a_lost_database_while_a_large_body_is_weighed_is_a_503_too(client, tech, settings):
    """The body limit asks who sent a large body; the session that says so lives in the database."""
    from django.contrib.sessions.backends.db import SessionStore

    settings.MAX_ANONYMOUS_REQUEST_BYTES = 100
    client.force_login(tech)
    with mock.patch.object(SessionStore, "load", failing):
        response = client.generic("POST", reverse("calibration:customer-new"), b"name=" + b"x" * 500,
                                  content_type="application/x-www-form-urlencoded")
    assert response.status_code == 503 and response["Retry-After"] == "5"


@pytest.mark.parametrize("debug", [False, True])  # production, and make run's DEBUG
def test_a_session_that_cannot_be_saved_while_the_database_restarts_is_a_503(client, tech, settings, debug):
    """Found by bench/load.py --faults: a signatory's issue answered 500 while PostgreSQL restarted, because
    the session, saved after the view, met the restart (Django's SessionInterrupted). Here the session's row
    cannot be written, as while the server shuts down; Django's own session code turns that into the
    interruption."""
    from django.contrib.sessions.models import Session

    settings.DEBUG = debug
    client.raise_request_exception = False
    client.force_login(tech)  # the first request after it writes the session (its last request's time)

    def shutting_down(*args, **kwargs):
        raise OperationalError("FATAL:  the database system is shutting down")

    with mock.patch.object(Session, "save", shutting_down):
        response = client.get(reverse("calibration:customers"))
    assert response.status_code == 503 and response["Retry-After"] == "5"
    assert b"The database cannot be reached just now" in response.content


def test_a_session_deleted_by_a_concurrent_logout_stays_djangos_answer(client, tech):
    """Not every interrupted session is a fault of the database: one deleted by a logout in a concurrent request
    keeps Django's 400 (its row is not there to update)."""
    from django.contrib.sessions.models import Session

    client.raise_request_exception = False
    client.force_login(tech)
    deleted = Session.objects.all().delete  # as the concurrent logout does, while this request runs

    with mock.patch("calibration.selectors.customers_list", side_effect=lambda *a, **k: deleted() and []):
        response = client.get(reverse("calibration:customers"))
    assert response.status_code == 400


def test_a_new_session_that_cannot_be_saved_while_the_database_restarts_is_a_503(client, tech):
    """An outside tester's case: an invitation's token, posted, is kept in a new (anonymous) session; creating
    it while the database restarts raised the database's own error from the session middleware, a 500."""
    from django.contrib.auth.tokens import default_token_generator
    from django.contrib.sessions.models import Session
    from django.utils.encoding import force_bytes
    from django.utils.http import urlsafe_base64_encode

    client.raise_request_exception = False
    path = reverse("invitation", args=[urlsafe_base64_encode(force_bytes(tech.pk))])

    def shutting_down(*args, **kwargs):
        raise OperationalError("FATAL:  the database system is shutting down")

    with mock.patch.object(Session, "save", shutting_down):
        response = client.post(path, {"token": default_token_generator.make_token(tech)})
    assert response.status_code == 503 and response["Retry-After"] == "5"
    assert b"The database cannot be reached just now" in response.content
    assert not Session.objects.exists()
    # and with the database back, the same post keeps the token and sends on to choose a password
    assert client.post(path, {"token": default_token_generator.make_token(tech)}).status_code == 302
