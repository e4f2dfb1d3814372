"""The insider of these tests owns the tables: they lift the database's own guard on the audit log first
(audit/append_only.py), as such an insider can, to show what the keyed chain still catches."""

import pytest
from django.db import connection

from audit import append_only as guard


@pytest.fixture
def table_owner(db):
    """The audit events may be updated and deleted during the test; the guard is put back after it."""
    with connection.cursor() as cursor:
        guard.lift(cursor.execute, connection.vendor)
    yield
    with connection.cursor() as cursor:
        guard.guard(cursor.execute, connection.vendor)
