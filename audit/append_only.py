"""The audit log is append-only in the database itself, not only by the application's habit.

On PostgreSQL the application's role loses UPDATE and DELETE on the events (it keeps INSERT and SELECT, and
TRUNCATE, which Django's flush and a restore's pg_restore --clean use); production runs the application as a
role that neither owns the table nor holds TRUNCATE (README, "Production"; ``manage.py check`` warns
otherwise). On SQLite, which has no roles, triggers refuse an UPDATE, a DELETE and an INSERT OR REPLACE of an
event: the tail of the log after its newest anchor cannot be cut off, nor an event rewritten in place.
Django's ``flush`` (the tests' reset of a database) lifts the triggers for its own statement and puts them
back (audit/management/commands/flush.py). Dropping a trigger or giving a privilege back is DDL an insider
must do on purpose, and what they then change the keyed chain and the anchors still reveal (verify_audit).
"""

EVENTS = "calibration_auditevent"
_REFUSE = "BEGIN SELECT RAISE(ABORT, 'the audit log is append-only'); END"
# Each trigger's whole statement: an UPDATE, a DELETE, and an INSERT that would replace an event (INSERT OR
# REPLACE deletes the row it conflicts with, which fires no DELETE trigger).
TRIGGERS = {
    "audit_events_are_append_only": f"CREATE TRIGGER audit_events_are_append_only BEFORE UPDATE ON {EVENTS} {_REFUSE}",
    "audit_events_are_never_deleted": f"CREATE TRIGGER audit_events_are_never_deleted BEFORE DELETE ON {EVENTS} "
                                      f"{_REFUSE}",
    "audit_events_are_never_replaced": f"CREATE TRIGGER audit_events_are_never_replaced BEFORE INSERT ON {EVENTS} "
                                       f"WHEN EXISTS (SELECT 1 FROM {EVENTS} WHERE id = NEW.id OR hash = NEW.hash) "
                                       f"{_REFUSE}",
}


def guard(execute, vendor: str) -> None:
    """Take UPDATE and DELETE on the events away (PostgreSQL), or refuse both (SQLite); ``execute`` runs one
    SQL statement (a schema editor's, or a cursor's: the insider tests lift and restore the guard)."""
    if vendor == "postgresql":
        execute(f"REVOKE UPDATE, DELETE ON {EVENTS} FROM PUBLIC, CURRENT_USER")
    elif vendor == "sqlite":
        for name, statement in TRIGGERS.items():
            execute(f"DROP TRIGGER IF EXISTS {name}")
            execute(statement)


def lift(execute, vendor: str) -> None:
    """What the tables' owner can do: give UPDATE and DELETE back, or drop the triggers."""
    if vendor == "postgresql":
        execute(f"GRANT UPDATE, DELETE ON {EVENTS} TO CURRENT_USER")
    elif vendor == "sqlite":
        for name in TRIGGERS:
            execute(f"DROP TRIGGER IF EXISTS {name}")


def guarded(connection) -> bool:
    """Whether the SQLite guard is in place: every trigger, each exactly as written here (a trigger of the
    same name that does nothing is no guard)."""
    with connection.cursor() as cursor:
        cursor.execute("SELECT name, sql FROM sqlite_master WHERE type = 'trigger' AND tbl_name = %s", [EVENTS])
        found = {name: " ".join(sql.split()) for name, sql in cursor.fetchall()}
    return all(found.get(name) == " ".join(statement.split()) for name, statement in TRIGGERS.items())


def weaknesses(connection) -> list[str]:
    """What lets the application's own database connection change or remove audit events: on PostgreSQL a
    role that owns the events table (it can give itself UPDATE and DELETE back), is a superuser, or holds
    UPDATE, DELETE or TRUNCATE on it; on SQLite a missing trigger. Empty when the guard holds, or before the
    table exists."""
    if EVENTS not in connection.introspection.table_names():
        return []
    if connection.vendor == "sqlite":
        return [] if guarded(connection) else [
            f"The SQLite triggers that refuse an UPDATE and a DELETE of an audit event are missing or changed on "
            f"{EVENTS}: "
            "run manage.py migrate, or restore them (audit/append_only.py)."]
    if connection.vendor != "postgresql":
        return []
    with connection.cursor() as cursor:
        cursor.execute("SELECT current_user, t.tableowner = current_user, r.rolsuper, "
                       "has_table_privilege(%s, 'UPDATE'), has_table_privilege(%s, 'DELETE'), "
                       "has_table_privilege(%s, 'TRUNCATE') FROM pg_tables t JOIN pg_roles r ON r.rolname = "
                       "current_user WHERE t.tablename = %s AND t.schemaname = current_schema()",
                       [EVENTS, EVENTS, EVENTS, EVENTS])
        row = cursor.fetchone()
    if row is None:
        return []
    role, owns, superuser, *held = row
    found = []
    if superuser:
        found.append(f"The application connects to PostgreSQL as {role}, a superuser: it can change or remove "
                     "any audit event.")
    if owns:
        found.append(f"The application's PostgreSQL role {role} owns {EVENTS}: it can give itself UPDATE and "
                     "DELETE back. Run migrate as the owner and the application as a role with SELECT and INSERT "
                     "only on it (README, Production; scripts/postgres-app-role.sql).")
    privileges = [name for name, has in zip(("UPDATE", "DELETE", "TRUNCATE"), held, strict=True) if has]
    if privileges and not superuser:
        found.append(f"The application's PostgreSQL role {role} holds {', '.join(privileges)} on {EVENTS}: it "
                     "can change or remove audit events.")
    return found
