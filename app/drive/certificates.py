"""Self-signed OPC UA application certificates for the drive link's tests and for trying
it out (`emma drive-sim --generate-cert DIR`); asyncua's generator (OPC 10000-6 6.2.2).

A real installation uses the certificates its site issues; the station trusts the drive
controller's by file (`--drive-server-cert`).
"""

from __future__ import annotations

import ipaddress
import os
from dataclasses import dataclass
from pathlib import Path

STATION_URI = "urn:emma:station"
"""The station's OPC UA application URI (in its certificate's subjectAltName)."""

SIMULATOR_URI = "urn:emma:drive-sim"
"""The drive simulator's application URI."""


class CertificateError(ValueError):
    """Certificates that cannot be made or read."""


@dataclass(frozen=True)
class Certificates:
    """The four files `make_certificates` writes (DER certificates, PEM keys)."""

    server_certificate: Path
    server_key: Path
    client_certificate: Path
    client_key: Path


def make_certificates(folder: Path, *, host: str = "127.0.0.1", days: int = 365) -> Certificates:
    """A certificate and key for the simulator (for `host`) and for the station, in
    `folder` (made if missing; files already there are kept)."""
    from asyncua.crypto.cert_gen import (
        dump_private_key_as_pem,
        generate_private_key,
        generate_self_signed_app_certificate,
    )
    from cryptography import x509
    from cryptography.hazmat.primitives.serialization import Encoding
    from cryptography.x509.oid import ExtendedKeyUsageOID

    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise CertificateError(f"cannot make {folder}: {error.strerror}") from None
    out = Certificates(
        folder / "drive-sim.der", folder / "drive-sim.pem", folder / "station.der",
        folder / "station.pem",
    )  # fmt: skip
    names: list[x509.GeneralName] = [x509.DNSName("localhost")]
    try:
        names.append(x509.IPAddress(ipaddress.ip_address(host)))
    except ValueError:
        names.append(x509.DNSName(host))
    server, client = ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH
    for cert, key, uri, usage, alt in (
        (out.server_certificate, out.server_key, SIMULATOR_URI, server, names),
        (out.client_certificate, out.client_key, STATION_URI, client, []),
    ):
        if cert.exists() and key.exists():
            continue
        private = generate_private_key()
        certificate = generate_self_signed_app_certificate(
            private,
            uri.rsplit(":", 1)[-1],
            {"organizationName": "EMMA station"},
            [x509.UniformResourceIdentifier(uri), *alt],
            [usage],
            days=days,
        )
        key.write_bytes(dump_private_key_as_pem(private))
        os.chmod(key, 0o600)
        cert.write_bytes(certificate.public_bytes(Encoding.DER))
    return out


def application_uri(certificate: Path) -> str | None:
    """The OPC UA application URI in a certificate's subjectAltName (PEM or DER), or None."""
    from cryptography import x509

    data = Path(certificate).read_bytes()
    try:
        cert = (
            x509.load_pem_x509_certificate(data)
            if data.startswith(b"-----BEGIN")
            else x509.load_der_x509_certificate(data)
        )
    except ValueError as error:
        raise CertificateError(f"{certificate} is not a certificate: {error}") from None
    try:
        names = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    except x509.ExtensionNotFound:
        return None
    uris = names.get_values_for_type(x509.UniformResourceIdentifier)
    return uris[0] if uris else None
