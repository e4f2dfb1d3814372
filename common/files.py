"""Files kept as received or issued: the abstract records that name them by storage name and SHA-256, and the
uploaded file as the services take it."""


from django.db import models

from common import storage


class StoredFile(models.Model):
    """A file kept in the file storage exactly as received or issued (common/storage.py): the row
    refers to it by its storage name and SHA-256, and every read checks the bytes against the digest."""

    stored_as = models.CharField(max_length=200, editable=False, help_text="Its name in the file storage")
    sha256 = models.CharField(max_length=64)

    class Meta:
        abstract = True

    @property
    def content(self) -> bytes:
        """The file's bytes, checked against its SHA-256 (read from the storage)."""
        return storage.read(self.stored_as, self.sha256)


class ReceivedFile(StoredFile):
    """An uploaded file, with the name it arrived under."""

    file_name = models.CharField(max_length=255)

    class Meta:
        abstract = True


