"""API tokens that expire, and end with the session's owner's say-so.

A token lives ``API_TOKEN_TTL_S`` seconds from when it was issued (default
eight hours, a working day); ``DELETE /api/v1/token/`` revokes it; logging out
and changing the password revoke every token of the account.
"""

from datetime import timedelta

from django.conf import settings
from django.contrib.auth import get_user_model
from django.contrib.auth.signals import user_logged_out
from django.db.models.signals import pre_save
from django.dispatch import receiver
from django.utils import timezone
from rest_framework.authentication import TokenAuthentication
from rest_framework.authtoken.models import Token
from rest_framework.exceptions import AuthenticationFailed


def token_ttl() -> timedelta:
    return timedelta(seconds=settings.API_TOKEN_TTL_S)


def fresh_token(user) -> Token:
    """The user's token, a new one when the old has expired."""
    token = Token.objects.filter(user=user).first()
    if token is not None and token.created + token_ttl() <= timezone.now():
        token.delete()
        token = None
    return token or Token.objects.create(user=user)


class ExpiringTokenAuthentication(TokenAuthentication):
    def authenticate_credentials(self, key):
        user, token = super().authenticate_credentials(key)
        if token.created + token_ttl() <= timezone.now():
            token.delete()
            raise AuthenticationFailed("The token has expired; ask for a new one at /api/v1/token/.")
        return user, token


@receiver(user_logged_out, dispatch_uid="revoke-tokens-on-logout")
def revoke_on_logout(sender, request, user, **kwargs):
    if user is not None:
        Token.objects.filter(user=user).delete()


@receiver(pre_save, sender=get_user_model(), dispatch_uid="revoke-tokens-on-password-change")
def revoke_on_password_change(sender, instance, **kwargs):
    if instance.pk is None:
        return
    stored = sender.objects.filter(pk=instance.pk).values_list("password", flat=True).first()
    if stored is not None and stored != instance.password:
        Token.objects.filter(user_id=instance.pk).delete()
