"""Files an outsider makes to check on the verify pages: signed with a key of their own, or built to cost
the checker as much as possible (issue #29)."""

import datetime
import io

from asn1crypto import keys as asn1_keys
from asn1crypto import x509 as asn1_x509
from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import NameOID
from pyhanko.pdf_utils import generic, writer
from pyhanko.pdf_utils.incremental_writer import IncrementalPdfFileWriter
from pyhanko.sign import fields, signers
from pyhanko_certvalidator.registry import SimpleCertificateStore


def self_made_key(common_name: str = "Anyone", organization: str = "Nobody's laboratory"):
    """A key and a self-signed certificate that chains to nothing of the laboratory's."""
    key = ec.generate_private_key(ec.SECP256R1())
    name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, common_name),
                      x509.NameAttribute(NameOID.ORGANIZATION_NAME, organization)])
    now = datetime.datetime.now(datetime.UTC)
    certificate = (x509.CertificateBuilder().subject_name(name).issuer_name(name).public_key(key.public_key())
                   .serial_number(x509.random_serial_number()).not_valid_before(now - datetime.timedelta(days=1))
                   .not_valid_after(now + datetime.timedelta(days=365))
                   .add_extension(x509.KeyUsage(True, True, False, False, False, False, False, False, False),
                                  critical=True)
                   .sign(key, hashes.SHA256()))
    return key, certificate


def pdf_signer(key, certificate, chain=()):
    der = serialization.Encoding.DER
    return signers.SimpleSigner(
        signing_cert=asn1_x509.Certificate.load(certificate.public_bytes(der)),
        signing_key=asn1_keys.PrivateKeyInfo.load(key.private_bytes(
            der, serialization.PrivateFormat.PKCS8, serialization.NoEncryption())),
        cert_registry=SimpleCertificateStore.from_certs(
            [asn1_x509.Certificate.load(c.public_bytes(der)) for c in chain]))


def sign(pdf: bytes, signer, subfilter=fields.SigSeedSubFilter.PADES) -> bytes:
    """``pdf`` signed (outside any event loop a browser test of the same worker may have left running)."""
    from reports.signing import outside_any_loop

    out = io.BytesIO()
    outside_any_loop(signers.sign_pdf, IncrementalPdfFileWriter(io.BytesIO(pdf)), signers.PdfSignatureMetadata(
        field_name="Signature", md_algorithm="sha256", subfilter=subfilter), signer=signer, output=out)
    return out.getvalue()


def nested_object_pdf(depth: int) -> bytes:
    """A small PDF signed by a self-made key whose catalog leads through a chain of ``depth`` dictionaries,
    each pointing twice at the next, with one incremental update after the signature that changes the last:
    a difference analysis that follows every path from the catalog walks 2^depth of them."""
    base = writer.PdfFileWriter()
    base.insert_page(generic.DictionaryObject({
        generic.pdf_name("/Type"): generic.pdf_name("/Page"),
        generic.pdf_name("/MediaBox"): generic.ArrayObject([generic.NumberObject(n) for n in (0, 0, 200, 200)]),
        generic.pdf_name("/Resources"): generic.DictionaryObject()}))
    last = base.add_object(generic.DictionaryObject({generic.pdf_name("/V"): generic.NumberObject(0)}))
    reference = last
    for _ in range(depth):
        reference = base.add_object(generic.DictionaryObject({generic.pdf_name("/A"): reference,
                                                              generic.pdf_name("/B"): reference}))
    base.root[generic.pdf_name("/Chain")] = reference
    unsigned = io.BytesIO()
    base.write(unsigned)
    signed = sign(unsigned.getvalue(), pdf_signer(*self_made_key()))
    update = IncrementalPdfFileWriter(io.BytesIO(signed))
    where = generic.Reference(last.idnum, last.generation, update.prev)
    changed = update.get_object(where)
    changed[generic.pdf_name("/V")] = generic.NumberObject(1)
    update.mark_update(where)
    out = io.BytesIO()
    update.write(out)
    return out.getvalue()


def year_zero_pdf(pdf: bytes) -> bytes:
    """``pdf`` signed by a self-made key whose CMS signing time is the GeneralizedTime 0000-01-01, which no
    Python datetime holds."""
    from asn1crypto import cms, core
    from pyhanko.sign import attributes
    from pyhanko.sign.signers import pdf_cms

    class YearZero(attributes.SigningTimeProvider):
        async def build_attr_value(self, dry_run=False):
            return cms.Time({"generalized_time": core.GeneralizedTime.load(b"\x18\x0f00000101000000Z")})

    providers = pdf_cms.Signer._signed_attr_providers

    def year_zero(self, *args, **kwargs):
        for provider in providers(self, *args, **kwargs):
            yield YearZero(None) if isinstance(provider, attributes.SigningTimeProvider) else provider

    pdf_cms.Signer._signed_attr_providers = year_zero
    try:
        # adbe.pkcs7.detached: its CMS carries the signing time (PAdES's does not)
        return sign(pdf, pdf_signer(*self_made_key()), fields.SigSeedSubFilter.ADOBE_PKCS7_DETACHED)
    finally:
        pdf_cms.Signer._signed_attr_providers = providers
