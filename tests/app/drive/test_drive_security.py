"""The drive link where it leaves the machine: Basic256Sha256 SignAndEncrypt with
certificates trusted by file, a user name and password, and what is refused."""

from __future__ import annotations

from pathlib import Path

import pytest
from _drive_sim import drive_sim, wait_for

from app.drive.certificates import STATION_URI, application_uri, make_certificates
from app.drive.client import OpcUaDrive
from app.drive.config import DriveAddressError, drive_config


def secured(tmp_path: Path, password: str = "s3cret-drive") -> tuple[Path, Path]:
    certs = tmp_path / "certs"
    users = tmp_path / "users.txt"
    users.write_text("station:s3cret-drive\n")
    credentials = tmp_path / "credentials.txt"
    credentials.write_text(f"station\n{password}\n")
    return certs, credentials


def test_an_encrypted_link_with_a_password_works(tmp_path: Path) -> None:
    certs, credentials = secured(tmp_path)
    made = make_certificates(certs)
    assert application_uri(made.client_certificate) == STATION_URI
    with drive_sim(
        tmp_path, "--generate-cert", str(certs), "--users", str(tmp_path / "users.txt")
    ) as sim:
        config = drive_config(
            sim.url, certificate=made.client_certificate, private_key=made.client_key,
            server_certificate=made.server_certificate, credentials=credentials,
        )  # fmt: skip
        drive = OpcUaDrive(config)
        try:
            assert drive.wait_connected(20.0) is not None, drive.link()
            assert drive.link() is None
        finally:
            drive.close()


@pytest.mark.parametrize("case", ["wrong password", "unencrypted", "untrusted station"])
def test_a_secured_drive_controller_refuses_what_it_does_not_trust(
    tmp_path: Path, case: str
) -> None:
    certs, credentials = secured(tmp_path, "wrong" if case == "wrong password" else "s3cret-drive")
    made = make_certificates(certs)
    stranger = make_certificates(tmp_path / "stranger")
    with drive_sim(
        tmp_path, "--generate-cert", str(certs), "--users", str(tmp_path / "users.txt")
    ) as sim:
        if case == "unencrypted":
            config = drive_config(sim.url)
        else:
            mine = stranger if case == "untrusted station" else made
            config = drive_config(
                sim.url, certificate=mine.client_certificate, private_key=mine.client_key,
                server_certificate=made.server_certificate, credentials=credentials,
            )  # fmt: skip
        drive = OpcUaDrive(config, retry_s=0.2)
        try:
            wait_for(lambda: drive.link() not in (None, "not connected yet"), "a refusal")
            assert drive.wait_connected(1.0) is None
            assert drive.link() is not None and "drive controller" in drive.link()  # type: ignore[operator]
        finally:
            drive.close()


def test_an_unencrypted_or_anonymous_link_off_this_machine_is_refused() -> None:
    with pytest.raises(DriveAddressError, match="must be encrypted"):
        drive_config("opc.tcp://192.0.2.7:4840")
    assert drive_config("opc.tcp://192.0.2.7:4840", insecure=True).kind == "opcua"
    with pytest.raises(DriveAddressError, match="never sent unencrypted"):
        drive_config("opc.tcp://192.0.2.7:4840", insecure=True, user="a", password="b")
    with pytest.raises(DriveAddressError, match="needs a password"):
        drive_config("opc.tcp://127.0.0.1:4840", user="a")


def test_credentials_files_and_certificates_are_checked(tmp_path: Path) -> None:
    short = tmp_path / "short.txt"
    short.write_text("only-a-name\n")
    with pytest.raises(DriveAddressError, match="first line and the password on its second"):
        drive_config("opc.tcp://127.0.0.1:4840", credentials=short)
    with pytest.raises(DriveAddressError, match="cannot read"):
        drive_config("opc.tcp://127.0.0.1:4840", credentials=tmp_path / "none.txt")
    config = drive_config("opc.tcp://127.0.0.1:4840", user="station", password="pw")
    assert "pw" not in repr(config) and "pw" not in config.describe()
