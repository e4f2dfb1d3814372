"""A signer the laboratory's CA has revoked cannot issue (#33, 1: PAdES-B-LT): readiness says so with the
day, the issue page issues nothing, and the signing itself refuses; a CRL that cannot vouch blocks too.
Apart from tests/reports/test_archive_timestamps.py, whose tests share one issued certificate."""

import datetime
import shutil

import pytest
from django.urls import reverse

from reports import demo_keys, signing, signing_keys
from reports.readiness import readiness
from tests.reports.test_archive_timestamps import revoking


def test_a_revoked_signer_cannot_issue_and_a_stale_crl_blocks_the_issue(calibration, people, client, settings,
                                                                       tmp_path):
    """A signer the CRL lists as revoked yesterday: readiness blocks the issue with the day, the issue page
    issues nothing, and the signing itself, which validates the signer with its revocation data first,
    refuses. A CRL past its next update, or unreadable, blocks too, before anyone types a password."""
    import html

    from reports.models import Certificate
    from reports.pdf import _pdf
    from tests.factories import PASSWORD, accepted, once

    now = datetime.datetime.now(datetime.UTC)
    accepted(calibration, people)
    revoking(tmp_path, settings, now - datetime.timedelta(days=1))
    item = {i.key: i for i in readiness(calibration).items}["revocation_unusable"]
    assert item.blocking and f"is revoked since {now - datetime.timedelta(days=1):%Y-%m-%d}" in item.reason
    client.force_login(people["signatory"])
    page = client.post(reverse("reports:issue", args=[calibration.pk]), {"password": PASSWORD, **once()},
                       follow=True)
    text = html.unescape(" ".join(page.content.decode().split()))
    assert page.status_code == 200 and "is revoked since" in text
    assert not Certificate.objects.filter(calibration=calibration).exists()
    with pytest.raises(signing_keys.SigningError, match="the signer's certificate cannot be shown valid with its "
                                                        "revocation data .*revoked"):
        signing.seal(_pdf("<p>A page</p>"), b"<x/>", number="CAL-1", revision=0, issued_at=now)
    folder = tmp_path / "ca"
    settings.SIGNING_CRL_FILE = str(demo_keys.write_demo_crl(folder, now=now - datetime.timedelta(days=30), days=7))
    item = {i.key: i for i in readiness(calibration).items}["revocation_unusable"]
    assert item.blocking and "SIGNING_CRL_FILE" in item.reason and "SIGNING_CRL_FILE" in item.fix
    (folder / "broken.crl").write_bytes(b"not a CRL")
    settings.SIGNING_CRL_FILE = str(folder / "broken.crl")
    item = {i.key: i for i in readiness(calibration).items}["revocation_unusable"]
    assert item.blocking and "not a CRL in PEM or DER" in item.reason
    settings.SIGNATURE_LEVEL = "B-T"  # no revocation data asked for: the CRL is not read at the issue
    assert "revocation_unusable" not in {i.key for i in readiness(calibration).items}


def test_a_crl_in_the_cas_name_signed_by_another_key_blocks(calibration, settings, tmp_path):
    """A CRL that names the demo CA as its issuer but is signed by another key: readiness says so, blocking."""
    from pathlib import Path

    from cryptography.hazmat.primitives import serialization
    from cryptography.hazmat.primitives.asymmetric import ec

    folder = tmp_path / "forger"
    folder.mkdir()
    shutil.copy(Path(settings.SIGNING_CHAIN_FILE), folder / demo_keys.FILES["chain"])
    (folder / demo_keys.FILES["ca_key"]).write_bytes(ec.generate_private_key(ec.SECP256R1()).private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()))
    settings.SIGNING_CRL_FILE = str(demo_keys.write_demo_crl(folder))
    item = {i.key: i for i in readiness(calibration).items}["revocation_unusable"]
    assert item.blocking and "is not signed by its issuer's key" in item.reason

