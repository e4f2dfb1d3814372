"""The suite runs on the database DATABASE_URL names (CI runs it on both)."""

import os

from django.db import connection


def test_the_suite_runs_on_the_database_of_database_url(db):
    url = os.environ.get("DATABASE_URL", "")
    expected = "postgresql" if url.startswith(("postgres://", "postgresql://")) else "sqlite"
    assert connection.vendor == expected


def test_passwords_are_hashed_with_argon2id_and_older_hashes_are_rehashed_at_login(db, settings):
    """Production hashes with Argon2id (the test settings use a fast hasher); a PBKDF2 account still logs in,
    and its hash is replaced by an Argon2id one as it does."""
    from django.contrib.auth.hashers import make_password
    from django.contrib.auth.models import User

    from config.settings import base

    settings.PASSWORD_HASHERS = base.PASSWORD_HASHERS
    user = User.objects.create_user("hashed", password="a long passphrase")
    assert user.password.startswith("argon2$argon2id$")
    User.objects.filter(pk=user.pk).update(password=make_password("a long passphrase", hasher="pbkdf2_sha256"))
    user.refresh_from_db()
    assert user.check_password("a long passphrase") and not user.check_password("a wrong one")
    user.refresh_from_db()
    assert user.password.startswith("argon2$argon2id$")
