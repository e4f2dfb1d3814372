from django.apps import AppConfig


class AccountsConfig(AppConfig):
    """The staff: roles, authorisations, invitations, API tokens, the slow-down of failed logins."""

    name = "accounts"
    verbose_name = "Accounts"

    def ready(self):
        from accounts import tokens  # noqa: F401 - token revocation on logout and password change
