"""``manage.py flush``, as Django's, through the audit log's guard on SQLite: its triggers refuse every DELETE
of an event (audit/append_only.py), so flush lifts them for its own statement and puts them back. The tests'
reset of a database between transactional tests is this command."""

from django.core.management.commands import flush
from django.db import connections

from audit import append_only


class Command(flush.Command):
    def handle(self, **options):
        connection = connections[options["database"]]
        if connection.vendor != "sqlite" or not _has_events(connection):
            return super().handle(**options)
        with connection.cursor() as cursor:
            append_only.lift(cursor.execute, connection.vendor)
        try:
            return super().handle(**options)
        finally:
            with connection.cursor() as cursor:
                append_only.guard(cursor.execute, connection.vendor)


def _has_events(connection) -> bool:
    return append_only.EVENTS in connection.introspection.table_names()
