"""Settings of the test suite: the base settings with a fast password hasher."""

from config.settings.base import *  # noqa: F403

# PBKDF2 is slow on purpose; tests that log users in need not be.
PASSWORD_HASHERS = ["django.contrib.auth.hashers.MD5PasswordHasher"]
