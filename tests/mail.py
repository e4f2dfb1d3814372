"""A mail backend whose server cannot be reached (settings.EMAIL_BACKEND = "tests.mail.Unreachable")."""

from django.core.mail.backends.base import BaseEmailBackend


class Unreachable(BaseEmailBackend):
    def send_messages(self, email_messages):
        raise ConnectionRefusedError(111, "Connection refused")
