"""The laboratory's signing key and its certificates, as the settings name them (README, Signing key).

Files outside the repository: a PEM key, certificate and chain (``SIGNING_KEY_FILE``, ``SIGNING_CERT_FILE``,
``SIGNING_CHAIN_FILE``), or one PKCS#12 file (``SIGNING_PKCS12_FILE``), with ``SIGNING_KEY_PASSPHRASE`` for
an encrypted one; ``SIGNING_TRUST_FILE`` the roots a verification trusts. Loaded once per set of settings;
reports/signing.py signs and checks with them, and readiness (reports/readiness.py) refuses an issue
the key cannot sign.
"""

import datetime
import functools
from dataclasses import dataclass
from pathlib import Path

from django.conf import settings


class SigningError(Exception):
    """The signing key or its certificates cannot be used: the message says which file and why."""


@dataclass(frozen=True)
class Credentials:
    key: object  # a cryptography private key
    certificate: object  # cryptography x509.Certificate of the signer
    chain: tuple  # the certificates above it, to the root

    @property
    def subject(self) -> str:
        return self.certificate.subject.rfc4514_string()


def configured() -> bool:
    return bool(settings.SIGNING_PKCS12_FILE or settings.SIGNING_KEY_FILE or settings.SIGNING_CERT_FILE)


def credentials() -> Credentials | None:
    """The laboratory's signing key and certificates, or None when none is installed."""
    if not configured():
        return None
    return _load(settings.SIGNING_KEY_FILE, settings.SIGNING_CERT_FILE, settings.SIGNING_CHAIN_FILE,
                 settings.SIGNING_PKCS12_FILE, settings.SIGNING_KEY_PASSPHRASE)


def _read(setting: str, path: str) -> bytes:
    if not path:
        raise SigningError(f"{setting} is not set")
    try:
        return Path(path).read_bytes()
    except OSError as error:
        raise SigningError(f"{setting} {path}: {error.strerror or error}") from None


@functools.lru_cache(maxsize=8)
def _load(key_file: str, cert_file: str, chain_file: str, pkcs12_file: str, passphrase: str) -> Credentials:
    from cryptography import x509
    from cryptography.hazmat.primitives import serialization
    from cryptography.hazmat.primitives.serialization import pkcs12

    secret = passphrase.encode() or None
    if pkcs12_file:
        try:
            key, certificate, chain = pkcs12.load_key_and_certificates(_read("SIGNING_PKCS12_FILE", pkcs12_file),
                                                                       secret)
        except ValueError as error:
            raise SigningError(f"SIGNING_PKCS12_FILE {pkcs12_file}: not a PKCS#12 file this passphrase opens "
                               f"({error})") from None
        if key is None or certificate is None:
            raise SigningError(f"SIGNING_PKCS12_FILE {pkcs12_file} holds no key and certificate")
        chain = tuple(chain)
    else:
        try:
            key = serialization.load_pem_private_key(_read("SIGNING_KEY_FILE", key_file), secret)
        except (ValueError, TypeError) as error:
            raise SigningError(f"SIGNING_KEY_FILE {key_file}: not a PEM private key this passphrase opens "
                               f"({error})") from None
        try:
            certificate = x509.load_pem_x509_certificate(_read("SIGNING_CERT_FILE", cert_file))
            chain = tuple(x509.load_pem_x509_certificates(_read("SIGNING_CHAIN_FILE", chain_file))) \
                if chain_file else ()
        except ValueError as error:
            raise SigningError(f"SIGNING_CERT_FILE or SIGNING_CHAIN_FILE: not PEM certificates ({error})") from None
    if certificate.public_key().public_numbers() != key.public_key().public_numbers():
        raise SigningError("the signing key is not the key of the signing certificate")
    return Credentials(key=key, certificate=certificate, chain=chain)


def problems(now: datetime.datetime) -> list[str]:
    """Why the installed key cannot sign now (none installed is not a problem here: see readiness)."""
    try:
        found = credentials()
    except SigningError as error:
        return [str(error)]
    if found is None:
        return []
    return _out_of_date(found, now, "the certificate")


def _out_of_date(found: Credentials, now: datetime.datetime, what: str) -> list[str]:
    """Each certificate of ``found`` (its own and its chain's) not valid ``now``, said with its dates."""
    return [f"{what} {c.subject.rfc4514_string()} is valid from {c.not_valid_before_utc:%Y-%m-%d} to "
            f"{c.not_valid_after_utc:%Y-%m-%d}" for c in (found.certificate, *found.chain)
            if not c.not_valid_before_utc <= now <= c.not_valid_after_utc]


def _certificates_in(setting: str, path: str) -> list:
    """The PEM certificates of the file a setting names; SigningError, naming it, when it holds none."""
    from cryptography import x509

    try:
        return x509.load_pem_x509_certificates(_read(setting, path))
    except ValueError as error:
        raise SigningError(f"{setting} {path}: not PEM certificates ({error})") from None


def trust_roots() -> list:
    """The certificates a verification trusts: SIGNING_TRUST_FILE, else the installed chain's roots."""
    if settings.SIGNING_TRUST_FILE:
        return _certificates_in("SIGNING_TRUST_FILE", settings.SIGNING_TRUST_FILE)
    found = credentials()
    return [c for c in (found.chain if found else ()) if c.issuer == c.subject]


def revocation_lists() -> list[bytes]:
    """The signing CA's CRLs (DER) that SIGNING_CRL_FILE holds, PEM or DER; [] when it is not set."""
    from cryptography import x509
    from cryptography.hazmat.primitives.serialization import Encoding

    if not settings.SIGNING_CRL_FILE:
        return []
    data = _read("SIGNING_CRL_FILE", settings.SIGNING_CRL_FILE)
    try:
        if b"-----BEGIN X509 CRL-----" not in data:
            return [x509.load_der_x509_crl(data).public_bytes(Encoding.DER)]
        blocks = data.split(b"-----END X509 CRL-----")[:-1]
        return [x509.load_pem_x509_crl(block + b"-----END X509 CRL-----\n").public_bytes(Encoding.DER)
                for block in blocks]
    except ValueError as error:
        raise SigningError(f"SIGNING_CRL_FILE {settings.SIGNING_CRL_FILE}: not a CRL in PEM or DER ({error})") from None


def revocation_problems(now: datetime.datetime) -> list[str]:
    """Why the CRLs of SIGNING_CRL_FILE cannot vouch for a signature made now: unreadable, or not current."""
    from cryptography import x509

    from reports.examination import revoked_by

    try:
        found = [x509.load_der_x509_crl(data) for data in revocation_lists()]
    except SigningError as error:
        return [str(error)]
    said = [f"the CRL of {crl.issuer.rfc4514_string()} in SIGNING_CRL_FILE is current from "
            f"{crl.last_update_utc:%Y-%m-%d} to {crl.next_update_utc:%Y-%m-%d}" for crl in found
            if crl.next_update_utc is None or not crl.last_update_utc <= now <= crl.next_update_utc]
    try:
        signer = credentials()
    except SigningError:  # the key's own problem, said as such (``problems``)
        signer = None
    issuers = {c.subject: c for c in (signer.chain if signer is not None else ())}
    for crl in found:
        issuer = issuers.get(crl.issuer)
        if issuer is not None and not crl.is_signature_valid(issuer.public_key()):
            said.append(f"the CRL of {crl.issuer.rfc4514_string()} in SIGNING_CRL_FILE is not signed by its "
                        f"issuer's key")
            continue
        entry = revoked_by(crl, signer.certificate, signer.chain) if signer is not None else None
        if entry is not None:
            said.append(f"the signer's certificate {signer.subject} is revoked since "
                        f"{entry.revocation_date_utc:%Y-%m-%d %H:%M} UTC (SIGNING_CRL_FILE)")
    return said


# -- the timestamp authority (PAdES-B-T) -------------------------------------------------------------------

LEVELS = ("B-B", "B-T", "B-LT", "B-LTA")  # PAdES baseline levels, each adding to the one before


def signature_level() -> str:
    """The PAdES level of the PDFs signed now: SIGNATURE_LEVEL, and B-B where no timestamp can be had."""
    return settings.SIGNATURE_LEVEL if timestamps() else "B-B"


def timestamps() -> str:
    """Where the PDF signatures' timestamps come from: "url", "local" (a demo's key) or "" (none: PAdES-B-B)."""
    if settings.SIGNATURE_LEVEL == "B-B":
        return ""
    if settings.TSA_URL.strip():
        return "url"
    return "local" if settings.TSA_KEY_FILE else ""


def local_authority() -> Credentials:
    """A timestamp authority's key and certificates in this process (a demo's: ``TSA_KEY_FILE``)."""
    return _load_authority(settings.TSA_KEY_FILE, settings.TSA_CERT_FILE, settings.TSA_CHAIN_FILE)


@functools.lru_cache(maxsize=4)
def _load_authority(key_file: str, cert_file: str, chain_file: str) -> Credentials:
    from cryptography import x509
    from cryptography.hazmat.primitives import serialization

    try:
        key = serialization.load_pem_private_key(_read("TSA_KEY_FILE", key_file), None)
        certificate = x509.load_pem_x509_certificate(_read("TSA_CERT_FILE", cert_file))
        chain = tuple(x509.load_pem_x509_certificates(_read("TSA_CHAIN_FILE", chain_file))) if chain_file else ()
    except (ValueError, TypeError) as error:
        raise SigningError(f"TSA_KEY_FILE, TSA_CERT_FILE or TSA_CHAIN_FILE: not PEM ({error})") from None
    if certificate.public_key().public_numbers() != key.public_key().public_numbers():
        raise SigningError("TSA_KEY_FILE is not the key of TSA_CERT_FILE")
    return Credentials(key=key, certificate=certificate, chain=chain)


def timestamp_problems(now: datetime.datetime) -> list[str]:
    """Why the configured timestamps cannot be had now, or could not be checked: TSA_URL not an http(s)
    address, the roots of timestamps unreadable, a local authority's files or dates. (A URL's answer is
    checked at each issue: reports/signing.py.)"""
    source = timestamps()
    if not source:
        return []
    from urllib.parse import urlsplit

    address = urlsplit(settings.TSA_URL.strip())
    if source == "url" and (address.scheme not in ("http", "https") or not address.hostname):
        return [f"TSA_URL {settings.TSA_URL!r} is not an http:// or https:// address"]
    try:
        signature_roots = trust_roots()
    except SigningError:  # the signing key's own problem, said as such (``problems``), not the authority's
        signature_roots = []
    try:
        timestamp_roots(signature_roots)
    except SigningError as error:
        return [str(error)]
    if source != "local":
        return []
    try:
        found = local_authority()
    except SigningError as error:
        return [str(error)]
    return _out_of_date(found, now, "the timestamp authority's certificate")


def timestamp_roots(signature_roots: list) -> list:
    """The certificates a verification trusts for timestamps: TSA_TRUST_FILE, else the local authority's
    roots and ``signature_roots`` (those of ``trust_roots``, read once by the caller)."""
    if settings.TSA_TRUST_FILE:
        return _certificates_in("TSA_TRUST_FILE", settings.TSA_TRUST_FILE)
    roots = list(signature_roots)
    if settings.TSA_CHAIN_FILE:
        roots += [c for c in _certificates_in("TSA_CHAIN_FILE", settings.TSA_CHAIN_FILE) if c.issuer == c.subject]
    return roots
