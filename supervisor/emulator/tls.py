"""Self-signed TLS material for the Spot emulator: a CA and a server certificate for `*.spot.robot`.

The Spot SDK opens every channel with the authority `<service>.spot.robot` as the TLS target
name, so the server certificate carries the wildcard SAN; clients trust the generated CA with
`sdk.load_robot_cert(ca_path)`.
"""

from __future__ import annotations

import datetime
import ipaddress
from dataclasses import dataclass
from pathlib import Path

from supervisor.errors import SupervisorError


@dataclass(frozen=True)
class TlsMaterial:
    """PEM bytes of the CA certificate, server certificate and server key, and where they were written."""

    ca_cert: bytes
    server_cert: bytes
    server_key: bytes
    ca_path: Path | None = None


def generate_tls(directory: str | Path | None = None, days: int = 7) -> TlsMaterial:
    """Generate a CA and a server certificate (SAN `*.spot.robot`, `spot.robot`, 127.0.0.1).

    With `directory`, writes `ca.pem`, `server.pem` and `server.key` there (the key readable by
    the owner only) and returns the CA path too.
    """
    try:
        from cryptography import x509
        from cryptography.hazmat.primitives import hashes, serialization
        from cryptography.hazmat.primitives.asymmetric import ec
        from cryptography.x509.oid import NameOID
    except ImportError as err:  # pragma: no cover - cryptography is a declared dependency
        raise SupervisorError("the Spot emulator needs the `cryptography` package (pip install cryptography)") from err

    now = datetime.datetime.now(datetime.timezone.utc)
    start, end = now - datetime.timedelta(minutes=5), now + datetime.timedelta(days=days)
    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca_name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "decision-nav Spot emulator CA")])
    ca_cert = (
        x509.CertificateBuilder()
        .subject_name(ca_name)
        .issuer_name(ca_name)
        .public_key(ca_key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(start)
        .not_valid_after(end)
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(
            x509.KeyUsage(
                digital_signature=True,
                content_commitment=False,
                key_encipherment=False,
                data_encipherment=False,
                key_agreement=False,
                key_cert_sign=True,
                crl_sign=True,
                encipher_only=False,
                decipher_only=False,
            ),
            critical=True,
        )
        .sign(ca_key, hashes.SHA256())
    )
    key = ec.generate_private_key(ec.SECP256R1())
    san = x509.SubjectAlternativeName(
        [
            x509.DNSName("*.spot.robot"),
            x509.DNSName("spot.robot"),
            x509.IPAddress(ipaddress.ip_address("127.0.0.1")),
        ]
    )
    cert = (
        x509.CertificateBuilder()
        .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "api.spot.robot")]))
        .issuer_name(ca_name)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(start)
        .not_valid_after(end)
        .add_extension(san, critical=False)
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(x509.ExtendedKeyUsage([x509.oid.ExtendedKeyUsageOID.SERVER_AUTH]), critical=False)
        .sign(ca_key, hashes.SHA256())
    )
    pem = serialization.Encoding.PEM
    material = TlsMaterial(
        ca_cert=ca_cert.public_bytes(pem),
        server_cert=cert.public_bytes(pem),
        server_key=key.private_bytes(pem, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()),
    )
    if directory is None:
        return material
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    (d / "ca.pem").write_bytes(material.ca_cert)
    (d / "server.pem").write_bytes(material.server_cert)
    key_path = d / "server.key"
    key_path.touch(mode=0o600, exist_ok=True)
    key_path.chmod(0o600)
    key_path.write_bytes(material.server_key)
    return TlsMaterial(material.ca_cert, material.server_cert, material.server_key, d / "ca.pem")
