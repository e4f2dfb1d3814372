"""What the domain apps tell the audit log, without importing it.

The records (``calibration``) and the certificates (``reports``) sit below the
``audit`` app, which imports them and never the other way round. A service
states what it did with ``events.record(...)`` inside its own transaction; the
audit app installs the log that writes it (``audit/apps.py``), so an action and
its event commit or roll back together. With no log installed, ``record``
refuses rather than losing the event.
"""

from typing import Protocol

from django.db import models

from common.hooks import Hook


class EventKind(models.TextChoices):
    LOGIN = "login", "Login"
    LOGIN_FAILED = "login_failed", "Failed login"
    SIGN_FAILED = "sign_failed", "Wrong signing password"
    LOCKOUT = "lockout", "Account locked after failed logins"
    LOGOUT = "logout", "Logout"
    PASSWORD = "password", "Password set or changed"
    UPLOAD = "upload", "R-table upload"
    CONFIGURATION = "configuration", "Calibrator configuration"
    REDUCTION = "reduction", "Reduction"
    SUBMISSION = "submission", "Submission for review"
    REVIEW = "review", "Review"
    DECISION_ASKED = "decision_asked", "Decision on the model check asked"
    MODEL_CHECK_DECIDED = "model_check_decided", "Model check decided"
    ISSUE = "issue", "Certificate issued"
    AMENDMENT = "amendment", "Certificate amended"
    REVISION_OPENED = "revision_opened", "Revision opened"  # a correction begun; nothing amended yet
    DOWNLOAD = "download", "Certificate download"
    VERIFICATION = "verification", "Verification check"
    RECORD = "record", "Record created or changed"
    SEAL = "seal", "Record sealed"


class EventLog(Protocol):
    def record(self, kind: str, *, user=None, username: str = "", obj=None, data: dict | None = None): ...

    def anchor_text(self) -> str: ...

    def unsealed(self, obj) -> list[str]: ...


_installed = Hook("audit log", "audit")
install = _installed.install


def record(kind: EventKind, *, user=None, username: str = "", obj=None, data: dict | None = None):
    """Append one event to the audit log, in the caller's transaction."""
    return _installed().record(kind, user=user, username=username, obj=obj, data=data)


def anchor_text() -> str:
    """The head of the audit chain (``audit-head ID HASH``), for a document kept outside the database."""
    return _installed().anchor_text()


def unsealed(obj) -> list[str]:
    """How a sealed record differs from its newest seal in the audit log ([] when it agrees): what was
    changed outside the application, or "no seal" for a record written outside it."""
    return _installed().unsealed(obj)
