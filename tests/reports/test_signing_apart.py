"""Signing apart from one shared certificate (tests/reports/test_signatures.py): verify_certificate on a
certificate issued and committed by the test, and readiness without a signing key (issue #21, parts 2 and 3)."""

import io

import pytest

from tests import factories
from tests.reports.test_signatures import flipped


@pytest.mark.django_db(transaction=True)
def test_verify_certificate_says_the_same_offline(tmp_path, calibration, people):
    from django.core.management import call_command

    issued = factories.issue(calibration, people)
    good, bad = tmp_path / "good.pdf", tmp_path / "bad.pdf"
    good.write_bytes(issued.pdf)
    bad.write_bytes(flipped(issued.pdf, len(issued.pdf) // 3))
    out = io.StringIO()
    call_command("verify_certificate", str(good), stdout=out)
    assert f"GENUINE: revision 0 of {issued.number}" in out.getvalue()
    assert "Signature: intact, trusted" in out.getvalue()
    with pytest.raises(SystemExit) as exit_:
        call_command("verify_certificate", str(bad), stdout=io.StringIO())
    assert exit_.value.code == 1
    dcc_file = tmp_path / "c.dcc.xml"
    dcc_file.write_bytes(issued.dcc)
    out = io.StringIO()
    call_command("verify_certificate", str(dcc_file), stdout=out)
    assert f"GENUINE: revision 0 of {issued.number}" in out.getvalue()


def test_without_a_key_a_real_laboratory_issues_nothing_and_a_demo_says_so(calibration, settings):
    from reports.readiness import readiness

    settings.SIGNING_KEY_FILE = settings.SIGNING_CERT_FILE = settings.SIGNING_CHAIN_FILE = ""
    settings.LAB_DEMO, settings.LAB_ADDRESS = False, "1 Test Road, Test Town"
    items = {item.key: item for item in readiness(calibration).items}
    assert items["signing_key_unset"].blocking
    settings.LAB_DEMO = True
    assert not {item.key: item for item in readiness(calibration).items}["signing_key_unset"].blocking
    settings.SIGNING_KEY_FILE, settings.SIGNING_CERT_FILE = "/no/such/key.pem", "/no/such/cert.pem"
    unusable = {item.key: item for item in readiness(calibration).items}["signing_key_unusable"]
    assert unusable.blocking and "/no/such/key.pem" in unusable.reason
