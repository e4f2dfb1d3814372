"""Received files as the services take them: read whole up to a limit, named, digested and stored as the last
step of a transaction, once nothing can refuse them."""

import hashlib
from dataclasses import dataclass
from pathlib import PurePath

from calibration import reduction as core
from common import storage


@dataclass(frozen=True)
class UploadedFile:
    name: str
    content: bytes

    @classmethod
    def received(cls, file, limit: int = core.MAX_FILE_BYTES) -> "UploadedFile":
        """A file of a request, read whole up to one byte more than ``limit``, so that the service says it
        is too large (never a file silently cut to the limit)."""
        return cls(name=file.name, content=file.read(limit + 1))


MAX_FILE_NAME = 255


STORED_SUFFIXES = (".csv", ".xlsx", ".txt", ".pdf")


def name_error(file, error_class):
    if len(file.name) > MAX_FILE_NAME:
        return error_class(file.name[:40] + "…", None, f"the file name is longer than {MAX_FILE_NAME} characters; "
                                                      "rename the file")
    return None


class NothingChanged(Exception):
    """Every file of an upload is already the plate's, byte for byte: nothing was stored."""

    def __init__(self, names: list[str]):
        self.names = names
        super().__init__(f"{', '.join(names)}: already uploaded, nothing changed.")


def sha256_of(file) -> str:
    return hashlib.sha256(file.content).hexdigest()


class UploadRejected(Exception):
    """The upload was refused; ``errors`` are the reasons, file by file."""

    def __init__(self, errors: list[core.ReductionInputError]):
        self.errors = errors
        super().__init__("; ".join(str(e) for e in errors))


def stored_fields(folder: str, file: UploadedFile) -> dict:
    """The fields that refer to an accepted file's bytes in the file storage.

    The bytes are written by ``store_files`` as the last step of the
    transaction, once nothing can refuse the upload any more."""
    digest = sha256_of(file)
    suffix = PurePath(file.name).suffix.lower()
    if suffix not in STORED_SUFFIXES:  # the stored name never carries what a user typed, only a known kind
        suffix = ".bin"
    return {"stored_as": storage.name_for(folder, digest, suffix), "sha256": digest}


def store_files(pairs) -> None:
    """Write the bytes of (uploaded file, its record) pairs, as received, before the transaction commits."""
    for file, record in pairs:
        storage.put(record.stored_as, file.content, record.sha256)
