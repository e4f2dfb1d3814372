"""The insider of these tests owns the tables: they lift the database's own guard on the audit log first
(audit/migrations/0005_append_only), as such an insider can, to show what the keyed chain still catches."""

import importlib

import pytest
from django.db import connection

guard = importlib.import_module("audit.migrations.0005_append_only")


@pytest.fixture
def table_owner(db):
    """The audit events may be updated and deleted during the test; the guard is put back after it."""
    with connection.cursor() as cursor:
        guard.lift(cursor.execute, connection.vendor)
    yield
    with connection.cursor() as cursor:
        guard.guard(cursor.execute, connection.vendor)
