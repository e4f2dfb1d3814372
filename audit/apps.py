from django.apps import AppConfig
from django.core import checks


class AuditConfig(AppConfig):
    name = "audit"
    verbose_name = "Audit"

    def ready(self):
        from audit import log, signals  # noqa: F401 - the audit of logins
        from common import events

        events.install(log)  # the domain apps' events are written here
        signals.connect_seals()  # every save of a sealed record appends its seal


@checks.register(checks.Tags.security)
def audit_keys_check(app_configs, **kwargs):
    """``AUDIT_KEYS`` well formed: every entry id:secret, each secret of at least 32 bytes."""
    from django.conf import settings
    from django.core.exceptions import ImproperlyConfigured

    from audit.keys import parse_audit_keys

    try:
        parse_audit_keys(settings.AUDIT_KEYS)
    except ImproperlyConfigured as error:
        return [checks.Error(str(error), id="audit.E001")]
    return []


@checks.register(checks.Tags.security, deploy=True)
def append_only_check(app_configs, **kwargs):
    """``check --deploy``, as the application's role: can this connection change or remove audit events?"""
    from django.db import DatabaseError, connection

    from audit import append_only

    try:
        found = append_only.weaknesses(connection)
    except DatabaseError:  # no database yet: nothing to say of its privileges
        return []
    return [checks.Warning(problem, id="audit.W001") for problem in found]


@checks.register("storage")
def storage_check(app_configs, **kwargs):
    """The file storage and the backup storage answer (``STORAGE``, README, Serving in production): a bucket
    missing, credentials refused or an endpoint down named before a server or a backup meets it."""
    from django.core.files.storage import InvalidStorageError, storages

    from common import storage

    found = []
    for alias, what in (("default", "the file storage"), ("backups", "the backup storage")):
        try:
            backend = storages[alias]
        except InvalidStorageError:
            found.append(checks.Error(f"{what} is not configured (STORAGES[{alias!r}])", id="audit.E002"))
            continue
        trouble = storage.unavailable(backend)
        if trouble is not None:
            found.append(checks.Error(f"{what} cannot be used: {trouble}", id="audit.E002",
                                      hint="check STORAGE and its S3_* and AWS_* settings (README, Configuration)"))
    return found
