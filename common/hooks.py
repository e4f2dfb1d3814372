"""A hook through which a lower app calls what a higher one installs at start-up (the audit log, the
certificates): unset, a call refuses rather than losing what it was asked to do."""

from django.core.exceptions import ImproperlyConfigured


class Hook:
    def __init__(self, what: str, app: str):
        self.what, self.app, self.installed = what, app, None

    def install(self, provider) -> None:
        self.installed = provider

    def __call__(self):
        """The installed provider; ImproperlyConfigured when its app is not installed."""
        if self.installed is None:
            raise ImproperlyConfigured(f"No {self.what} is installed: INSTALLED_APPS must hold '{self.app}'")
        return self.installed
