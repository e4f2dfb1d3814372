"""The suite runs on the database DATABASE_URL names (CI runs it on both)."""

import os

from django.db import connection


def test_the_suite_runs_on_the_database_of_database_url(db):
    url = os.environ.get("DATABASE_URL", "")
    expected = "postgresql" if url.startswith(("postgres://", "postgresql://")) else "sqlite"
    assert connection.vendor == expected
