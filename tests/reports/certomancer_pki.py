"""A test PKI of certomancer's served over HTTP on 127.0.0.1 (werkzeug, in a thread): its timestamp authority,
CRL repository and OCSP responder, for the tests of long-term signatures (#33, 1).

``ROOT`` is the YAML of a self-signed root valid 2020-2060, to put under a PKI architecture's ``certs``; keys
are RSA-2048, made for each test.
"""

import contextlib
import threading

ROOT = """      root:
        subject: root
        subject-key: root
        issuer: root
        authority-key: root
        validity: {{valid-from: "2020-01-01T00:00:00+0000", valid-to: "2060-01-01T00:00:00+0000"}}
        extensions:
          - {{id: basic_constraints, critical: true, value: {{ca: true}}}}
          - id: key_usage
            critical: true
            smart-value: {{schema: key-usage, params: [digital_signature, key_cert_sign, crl_sign]}}
"""


class Pki:
    """A served architecture: its certificates as PEM files, and the server (``stop`` ends it early)."""

    def __init__(self, architecture, folder, server):
        self._architecture, self.folder, self._server = architecture, folder, server
        self.url = f"http://127.0.0.1:{server.server_port}"

    def certificate(self, name: str):
        """The PEM file of the architecture's certificate ``name`` (and its key's, ``{name}.key.pem``)."""
        from asn1crypto import pem
        from certomancer.registry import CertLabel

        path = self.folder / f"{name}.pem"
        path.write_bytes(pem.armor("CERTIFICATE", self._architecture.get_cert(CertLabel(name)).dump()))
        return path

    def stop(self) -> None:
        self._server.shutdown()


@contextlib.contextmanager
def served(template: str, architecture: str, keys: tuple[str, ...], folder):
    """The PKI of the YAML ``template`` (``{port}`` and ``{keys}`` filled in) served while the block runs."""
    from certomancer.integrations.animator import Animator, AnimatorArchStore
    from certomancer.registry import ArchLabel, CertomancerConfig
    from cryptography.hazmat.primitives import serialization
    from cryptography.hazmat.primitives.asymmetric import rsa
    from werkzeug.serving import make_server

    folder.mkdir()
    for name in keys:
        (folder / f"{name}.key.pem").write_bytes(rsa.generate_private_key(65537, 2048).private_bytes(
            serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()))
    server = make_server("127.0.0.1", 0, lambda environ, respond: app(environ, respond))
    config = CertomancerConfig.from_yaml(template.format(port=server.server_port, keys=folder),
                                         key_search_dir=str(folder))
    app = Animator(AnimatorArchStore(config.pki_archs), with_web_ui=False, allow_time_override=False)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    pki = Pki(config.pki_archs[ArchLabel(architecture)], folder, server)
    try:
        yield pki
    finally:
        server.shutdown()
