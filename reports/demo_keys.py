"""A demo certificate authority and a signer named after the laboratory, and a demo timestamp authority
(``manage.py demo_signer``, the tests).

Plain ``cryptography``, no Django: the test suite makes its own before Django starts. Every certificate
says it is a demo in its name; a real laboratory installs a key and certificate from its CA, and names the
timestamp authority it uses, instead (README, Signing key).
"""

import datetime
from pathlib import Path

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec, rsa
from cryptography.x509.oid import NameOID

FILES = {"key": "signer.key", "cert": "signer.pem", "chain": "chain.pem", "ca_key": "root.key", "crl": "root.crl"}
TSA_FILES = {"tsa_key": "tsa.key", "tsa_cert": "tsa.pem", "tsa_chain": "tsa-root.pem"}


def _name(laboratory: str, role: str) -> x509.Name:
    """The laboratory's name with the role after it (X.509 names hold 64 characters: a long name is cut)."""
    return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, f"{laboratory[:63 - len(role)]} {role}"),
                      x509.NameAttribute(NameOID.ORGANIZATION_NAME, laboratory[:64])])


def _usage(*, sign_certificates: bool) -> x509.KeyUsage:
    return x509.KeyUsage(digital_signature=not sign_certificates, content_commitment=not sign_certificates,
                         key_encipherment=False, data_encipherment=False, key_agreement=False,
                         key_cert_sign=sign_certificates, crl_sign=sign_certificates, encipher_only=False,
                         decipher_only=False)


def _pair(laboratory: str, root_role: str, leaf_role: str, key, now: datetime.datetime, years: int,
          *extensions: x509.ExtensionType, crl_at: str = ""):
    """A root of its own (valid ``years`` + 5) and a leaf for ``key`` it certifies (valid ``years``, with
    ``extensions`` besides the usual, critical, and naming its CRL at ``crl_at`` when given): (root key, root,
    leaf)."""
    root_key = ec.generate_private_key(ec.SECP256R1())
    root_name = _name(laboratory, root_role)
    since = now - datetime.timedelta(days=1)
    root = (x509.CertificateBuilder().subject_name(root_name).issuer_name(root_name)
            .public_key(root_key.public_key()).serial_number(x509.random_serial_number())
            .not_valid_before(since).not_valid_after(now + datetime.timedelta(days=365 * (years + 5)))
            .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
            .add_extension(_usage(sign_certificates=True), critical=True)
            .add_extension(x509.SubjectKeyIdentifier.from_public_key(root_key.public_key()), critical=False)
            .sign(root_key, hashes.SHA256()))
    leaf = (x509.CertificateBuilder().subject_name(_name(laboratory, leaf_role))
            .issuer_name(root_name).public_key(key.public_key()).serial_number(x509.random_serial_number())
            .not_valid_before(since).not_valid_after(now + datetime.timedelta(days=365 * years))
            .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
            .add_extension(_usage(sign_certificates=False), critical=True)
            .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()), critical=False)
            .add_extension(x509.AuthorityKeyIdentifier.from_issuer_public_key(root_key.public_key()), critical=False))
    for extension in extensions:
        leaf = leaf.add_extension(extension, critical=True)
    if crl_at:
        leaf = leaf.add_extension(x509.CRLDistributionPoints([x509.DistributionPoint(
            full_name=[x509.UniformResourceIdentifier(crl_at)], relative_name=None, reasons=None,
            crl_issuer=None)]), critical=False)
    return root_key, root, leaf.sign(root_key, hashes.SHA256())


def _write_key(path: Path, key) -> None:
    """A private key as PEM, PKCS#8, readable by its owner only."""
    path.write_bytes(key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                       serialization.NoEncryption()))
    path.chmod(0o600)


def _write(folder: Path, files: dict, key, leaf, root) -> dict[str, Path]:
    """The key, the leaf and the root, as ``files`` names them (key, certificate, chain: its first three)."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = {role: folder / name for role, name in files.items()}
    key_path, cert_path, chain_path = list(paths.values())[:3]
    _write_key(key_path, key)
    cert_path.write_bytes(leaf.public_bytes(serialization.Encoding.PEM))
    chain_path.write_bytes(root.public_bytes(serialization.Encoding.PEM))
    return paths


# Where the demo signer's certificate says its CRL is published: a name that never resolves (RFC 6761), since
# a demo is offline; the CRL itself is the file ``root.crl`` (SIGNING_CRL_FILE), embedded at each signature.
DEMO_CRL_URL = "http://crl.demo.invalid/root.crl"
CRL_DAYS = 400  # how long a demo CRL is current: ``manage.py demo_signer`` writes a new one at each ``make run``


def make_demo_signer(folder: Path, laboratory: str, *, now: datetime.datetime | None = None,
                     years: int = 5) -> dict[str, Path]:
    """Write a demo root CA and a signer it certifies into ``folder``: the signer's key (PEM, PKCS#8), its
    certificate (naming ``DEMO_CRL_URL``), the chain (the root), the root's key and its CRL (none revoked).
    Returns the five paths (``FILES``' keys)."""
    key = ec.generate_private_key(ec.SECP256R1())
    now = now or datetime.datetime.now(datetime.UTC)
    root_key, root, signer = _pair(laboratory, "DEMO root CA", "(DEMO signer)", key, now, years,
                                   crl_at=DEMO_CRL_URL)
    paths = _write(folder, FILES, key, signer, root)
    _write_key(paths["ca_key"], root_key)
    write_demo_crl(folder, now=now)
    return paths


def write_demo_crl(folder: Path, revoked: tuple[tuple[int, datetime.datetime], ...] = (), *,
                   now: datetime.datetime | None = None, days: int = CRL_DAYS) -> Path:
    """The demo root's CRL (PEM) in ``folder``, issued ``now`` and current for ``days``, listing ``revoked``:
    (serial number, date of revocation) pairs."""
    now = now or datetime.datetime.now(datetime.UTC)
    root_key = serialization.load_pem_private_key((folder / FILES["ca_key"]).read_bytes(), None)
    root = x509.load_pem_x509_certificate((folder / FILES["chain"]).read_bytes())
    builder = (x509.CertificateRevocationListBuilder().issuer_name(root.subject).last_update(now)
               .next_update(now + datetime.timedelta(days=days))
               .add_extension(x509.CRLNumber(int(now.timestamp())), critical=False)
               .add_extension(x509.AuthorityKeyIdentifier.from_issuer_public_key(root_key.public_key()),
                              critical=False))
    for serial, when in revoked:
        builder = builder.add_revoked_certificate(
            x509.RevokedCertificateBuilder().serial_number(serial).revocation_date(when).build())
    path = folder / FILES["crl"]
    path.write_bytes(builder.sign(root_key, hashes.SHA256()).public_bytes(serialization.Encoding.PEM))
    return path


def make_demo_tsa(folder: Path, laboratory: str, *, now: datetime.datetime | None = None,
                  years: int = 10) -> dict[str, Path]:
    """Write a demo timestamp authority into ``folder``: a root of its own ("DEMO timestamp root") and the
    TSA's key and certificate (extended key usage timeStamping, critical, as RFC 3161 asks), valid ``years``.
    Apart from the signer's CA, so that an installed demo signer keeps its root when a TSA is added.
    Returns the three paths (``TSA_FILES``' keys)."""
    key = rsa.generate_private_key(65537, 2048)  # RSA: pyHanko's authority in the process signs with RSA only
    _, root, tsa = _pair(laboratory, "DEMO timestamp root", "DEMO timestamp authority", key,
                      now or datetime.datetime.now(datetime.UTC), years,
                      x509.ExtendedKeyUsage([x509.oid.ExtendedKeyUsageOID.TIME_STAMPING]))
    return _write(folder, TSA_FILES, key, tsa, root)


def environment(paths: dict[str, Path]) -> dict[str, str]:
    """The settings' environment variables for the files of ``make_demo_signer`` (and ``make_demo_tsa``)."""
    names = {"key": "SIGNING_KEY_FILE", "cert": "SIGNING_CERT_FILE", "chain": "SIGNING_CHAIN_FILE",
             "crl": "SIGNING_CRL_FILE",
             "tsa_key": "TSA_KEY_FILE", "tsa_cert": "TSA_CERT_FILE", "tsa_chain": "TSA_CHAIN_FILE"}
    return {names[role]: str(path) for role, path in paths.items() if role in names}
