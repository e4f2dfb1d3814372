"""Logins and failed logins go to the audit log (Django announces them as signals), and every save of a
sealed record appends its seal (audit/seals.py)."""

from axes.signals import user_locked_out
from django.contrib.auth import get_user_model
from django.contrib.auth.signals import user_logged_in, user_logged_out, user_login_failed
from django.db.models.signals import m2m_changed, post_save, pre_save
from django.dispatch import receiver

from audit import log as audit
from audit import seals
from audit.models import AuditEvent
from common.clients import client_address


@receiver(user_logged_in, dispatch_uid="audit-login")
def login(sender, request, user, **kwargs):
    audit.record(AuditEvent.Kind.LOGIN, user=user, data={"address": _address(request)})


@receiver(user_login_failed, dispatch_uid="audit-login-failed")
def login_failed(sender, credentials, request=None, **kwargs):
    # a wrong password typed to sign a certificate is not a failed login (reports/services.py says which)
    kind = AuditEvent.Kind.SIGN_FAILED if credentials.get("purpose") == "signing" else AuditEvent.Kind.LOGIN_FAILED
    audit.record(kind, username=str(credentials.get("username", ""))[:150], data={"address": _address(request)})


@receiver(user_logged_out, dispatch_uid="audit-logout")
def logout(sender, request, user, **kwargs):
    if user is not None:
        audit.record(AuditEvent.Kind.LOGOUT, user=user, data={"address": _address(request)})


@receiver(pre_save, sender=get_user_model(), dispatch_uid="audit-password-before")
def _password_before(sender, instance, raw=False, **kwargs):
    if raw or instance.pk is None:
        instance._audit_password_changed = instance.pk is None and instance.has_usable_password()
        return
    stored = sender.objects.filter(pk=instance.pk).values_list("password", flat=True).first()
    instance._audit_password_changed = stored is not None and stored != instance.password


@receiver(post_save, sender=get_user_model(), dispatch_uid="audit-password-after")
def _password_after(sender, instance, created, raw=False, **kwargs):
    if raw or not getattr(instance, "_audit_password_changed", False):
        return
    instance._audit_password_changed = False
    audit.record(AuditEvent.Kind.PASSWORD, username=instance.get_username(), obj=instance, data={
        "usable": instance.has_usable_password(), "created": created})


@receiver(user_locked_out, dispatch_uid="audit-lockout")
def locked_out(sender, request, username, ip_address, **kwargs):
    from accounts.reentry import SIGNING_SUFFIX

    username = str(username or "")
    data = {"address": ip_address}
    if username.endswith(SIGNING_SUFFIX):  # the signing form locked, not the account's logins
        username, data["scope"] = username.removesuffix(SIGNING_SUFFIX), "signing"
    audit.record(AuditEvent.Kind.LOCKOUT, username=username[:150], data=data)


def _address(request) -> str:
    return client_address(request)


def _only_login(update_fields) -> bool:
    return update_fields is not None and set(update_fields) <= {"last_login"}


def _check_before_save(sender, instance, raw=False, update_fields=None, **kwargs):
    """Before a sealed record is saved again, its row as stored against its newest seal: a change made outside
    the application is kept in the next seal (``changed_outside``), never sealed over unseen."""
    if raw or instance.pk is None or _only_login(update_fields):
        return
    stored = sender._base_manager.filter(pk=instance.pk).first()
    if stored is not None:
        # the one save that follows a bulk insert of the record's related rows expects those to differ
        related_inserted, instance._related_inserted = getattr(instance, "_related_inserted", False), False
        instance._changed_outside = seals.unsealed(stored, before_save=related_inserted)


def _seal_saved(sender, instance, created=False, raw=False, update_fields=None, **kwargs):
    if raw or _only_login(update_fields):
        return  # a fixture being loaded; a login's time, which nothing rests on
    seals.seal(instance, created=created)


def _seal_roles(sender, instance, action, reverse, pk_set, **kwargs):
    if action in ("pre_add", "pre_remove", "pre_clear"):
        if not reverse:
            instance._changed_outside = seals.unsealed(instance)
        return
    if action not in ("post_add", "post_remove", "post_clear"):
        return
    users = [instance] if not reverse else list(get_user_model().objects.filter(pk__in=pk_set or ()))
    for user in users:
        if hasattr(user, "_prefetched_objects_cache"):
            user._prefetched_objects_cache.pop("groups", None)
        seals.seal(user)


def _seal_rtables(sender, instance, action, reverse, pk_set, **kwargs):
    """A reduction's r-tables are set after it is saved: its seal follows."""
    if reverse:
        return
    if action in ("pre_add", "pre_remove", "pre_clear") and instance.pk is not None:
        instance._changed_outside = seals.unsealed(instance)
    elif action in ("post_add", "post_remove", "post_clear"):
        seals.seal(instance)


def connect_seals():
    from calibration.models import Reduction

    for model in seals.sealed_models():
        pre_save.connect(_check_before_save, sender=model, dispatch_uid=f"seal-check-{model._meta.label_lower}")
        post_save.connect(_seal_saved, sender=model, dispatch_uid=f"seal-{model._meta.label_lower}")
    m2m_changed.connect(_seal_roles, sender=get_user_model().groups.through, dispatch_uid="seal-roles")
    m2m_changed.connect(_seal_rtables, sender=Reduction.rtables.through, dispatch_uid="seal-reduction-rtables")
