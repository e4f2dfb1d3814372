"""API tokens: hashed, one per device, expiring, and ended by their owner's say-so.

``POST /api/v1/token/`` issues a new key each time it is asked (one per device or script) and stores only
its HMAC-SHA256 under the server's secret (``ApiToken``): the key is shown once. A new SECRET_KEY ends every
token. A token lives ``API_TOKEN_TTL_S`` seconds from when it
was issued (default eight hours, a working day); ``DELETE /api/v1/token/`` revokes the one it is sent
with; logging out, changing the password and deactivating the account revoke every token of the account.
"""

import secrets
from datetime import timedelta

from django.conf import settings
from django.contrib.auth import get_user_model
from django.contrib.auth.signals import user_logged_out
from django.db.models.signals import pre_save
from django.dispatch import receiver
from django.utils import timezone
from django.utils.crypto import salted_hmac
from rest_framework.authentication import TokenAuthentication
from rest_framework.exceptions import AuthenticationFailed

from accounts.models import ApiToken


def token_ttl() -> timedelta:
    return timedelta(seconds=settings.API_TOKEN_TTL_S)


def digest_of(key: str) -> str:
    """The key's HMAC-SHA256 under the server's secret (SECRET_KEY, which the database never holds): a row
    written by hand with a digest of a key of one's choosing authenticates nothing."""
    # the salt every stored digest was made with (named after the module that first held it): changed, every
    # token issued before would stop authenticating
    return salted_hmac("calibration.tokens.api-token", key, algorithm="sha256").hexdigest()


def _owner_of(key: str) -> int | None:
    """The account a key names (``<user id>.<secret>``): a token row moved to another account in the database
    no longer matches its key."""
    owner, dot, _ = key.partition(".")
    return int(owner) if dot and owner.isdigit() and len(owner) < 12 else None


def new_token(user) -> tuple[ApiToken, str]:
    """A new token of ``user`` and its key (the key is not stored: only its keyed digest)."""
    key = f"{user.pk}.{secrets.token_urlsafe(32)}"
    return ApiToken.objects.create(user=user, digest=digest_of(key), prefix=key[:8]), key


def token_for_key(key: str) -> ApiToken:
    """The live token of an active account with this key; AuthenticationFailed with the reason otherwise."""
    token = ApiToken.objects.select_related("user").filter(digest=digest_of(key), user_id=_owner_of(key)).first()
    if token is None or not token.user.is_active:
        raise AuthenticationFailed("Invalid token.")
    if token.created_at + token_ttl() <= timezone.now():
        token.delete()
        raise AuthenticationFailed("The token has expired; ask for a new one at /api/v1/token/.")
    return token


class HashedTokenAuthentication(TokenAuthentication):
    """``Authorization: Token <key>`` (DRF's header parsing), the key checked against the stored keyed digest
    of every live token instead of a key stored in clear."""

    def authenticate_credentials(self, key):
        token = token_for_key(key)
        return token.user, token


@receiver(user_logged_out, dispatch_uid="revoke-tokens-on-logout")
def revoke_on_logout(sender, request, user, **kwargs):
    if user is not None:
        ApiToken.objects.filter(user=user).delete()


@receiver(pre_save, sender=get_user_model(), dispatch_uid="revoke-tokens-on-password-change")
def revoke_on_password_change(sender, instance, **kwargs):
    if instance.pk is None:
        return
    stored = sender.objects.filter(pk=instance.pk).values_list("password", flat=True).first()
    if stored is not None and stored != instance.password:
        ApiToken.objects.filter(user_id=instance.pk).delete()
