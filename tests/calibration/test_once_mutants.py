"""What the one-time tokens promise, each held by a test that fails when the promise is broken (the mutants of
common/once.py that its page tests let through: scripts/mutate.py).

The token's request is the form's post as the views read it (``once.refusal`` and ``once.release`` are all the
views call); the cache is the shared one of the servers (the database's), its clock set by the test."""

import base64
import datetime
import types

import pytest
from django.core.cache.backends import base as cache_base
from django.core.cache.backends import db as cache_db
from django.test import RequestFactory

from common import once


def post(token: str):
    return RequestFactory().post("/calibrations/1/issue/", {once.FIELD: token})


def test_a_token_is_sixteen_random_bytes_written_url_safe():
    tokens = {once.new_token() for _ in range(50)}
    assert len(tokens) == 50
    for token in tokens:
        assert len(base64.urlsafe_b64decode(token + "==")) == 16  # 128 bits: no guessing another's form


@pytest.fixture
def clock(monkeypatch):
    """The cache's clock, set by the test (whole seconds: the database cache keeps no fraction)."""
    now = [1_800_000_000.0]
    monkeypatch.setattr(cache_base, "time", types.SimpleNamespace(time=lambda: now[0]))
    monkeypatch.setattr(cache_db, "tz_now", lambda: datetime.datetime.fromtimestamp(now[0], tz=datetime.UTC))
    return now


@pytest.mark.django_db
def test_a_used_token_is_held_for_an_hour_and_no_longer(clock):
    token = once.new_token()
    assert once.refusal(post(token)) is None
    start = clock[0]
    clock[0] = start + 3600  # the hour's last second: still used
    assert once.refusal(post(token)) == once.ALREADY_RECEIVED
    clock[0] = start + 3601  # past it: the cache has let it go
    assert once.refusal(post(token)) is None


@pytest.mark.django_db
def test_a_token_is_read_by_its_first_64_characters():
    """A token is at most 64 characters to the cache: one longer than that costs no longer a key, and two that
    differ within their first 64 are two tokens."""
    stem = "a" * 63
    assert once.refusal(post(stem + "x")) is None
    assert once.refusal(post(stem + "y")) is None  # they differ at the 64th character: another form
    assert once.refusal(post(stem + "x" + "tail")) == once.ALREADY_RECEIVED  # the same first 64
    assert once.refusal(post(stem + "y" + "other tail")) == once.ALREADY_RECEIVED


@pytest.mark.django_db
def test_a_released_token_acts_again_and_only_once_more():
    token = once.new_token()
    assert once.refusal(post(token)) is None
    once.release(post(token))
    assert once.refusal(post(token)) is None
    assert once.refusal(post(token)) == once.ALREADY_RECEIVED
    once.release(post(""))  # a post without a token releases nothing
    assert once.refusal(post(token)) == once.ALREADY_RECEIVED
