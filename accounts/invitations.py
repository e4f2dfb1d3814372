"""The invitation of a new account: a link with which it chooses its password (Django's password-reset
token), mailed to the invitee alone. The one who invites never sees it, so an administrator cannot invite a
puppet account and use it (ISO/IEC 17025 6.2: nobody authorises themselves)."""

import smtplib

from django.conf import settings
from django.contrib.auth.tokens import default_token_generator
from django.core.mail import send_mail
from django.urls import reverse
from django.utils.encoding import force_bytes
from django.utils.http import urlsafe_base64_encode


def set_password_link(request, user) -> str:
    """The invitation page, with the token in the fragment: the browser keeps it, never sends it (it is
    posted from the page, config.views.invitation), so no access log holds a working link."""
    page = reverse("invitation", kwargs={"uidb64": urlsafe_base64_encode(force_bytes(user.pk))})
    return f"{request.build_absolute_uri(page)}#{default_token_generator.make_token(user)}"


def send_invitation(request, user) -> None:
    """Mail ``user`` their link to choose a password (valid PASSWORD_RESET_TIMEOUT, once)."""
    days = settings.PASSWORD_RESET_TIMEOUT / 86400
    send_mail(
        subject=f"Your account at {settings.LAB_NAME}",
        message=(f"Hello {user.get_full_name() or user.username},\n\nan account '{user.username}' was opened for "
                 f"you at {settings.LAB_NAME}. Choose its password here (the link works once, for "
                 f"{days:g} day{'s' if days != 1 else ''}):\n\n{set_password_link(request, user)}\n\n"
                 "If you did not expect this, ignore this mail.\n"),
        from_email=settings.DEFAULT_FROM_EMAIL, recipient_list=[user.email], fail_silently=False)


class NotMailed(Exception):
    """The invitation could not be mailed (the mail server refused or could not be reached)."""


def mailer(request):
    """What the services call to mail an invitation from this request's site, last in their transaction; a
    mail that cannot be sent raises NotMailed (which undoes the account)."""
    def invite(user) -> None:
        try:
            send_invitation(request, user)
        except (OSError, smtplib.SMTPException) as error:
            raise NotMailed(f"the invitation to {user.email or 'the account'} could not be mailed ({error}): "
                            "nothing was saved. Check the mail settings (EMAIL_HOST, README \"Production\") and "
                            "invite again.") from error
    return invite
