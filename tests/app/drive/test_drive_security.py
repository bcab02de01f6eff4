"""The drive link where it leaves the machine: Basic256Sha256 SignAndEncrypt with
certificates trusted by file, a user name and password, and what is refused."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
from _drive_sim import DriveSim, drive_sim, wait_for

from app.drive.certificates import (
    STATION_URI,
    Certificates,
    application_uri,
    make_certificates,
)
from app.drive.client import OpcUaDrive
from app.drive.config import DriveAddressError, drive_config


@dataclass
class Secured:
    """One encrypted simulator (users: station / s3cret-drive) and the certificates."""

    sim: DriveSim
    made: Certificates
    stranger: Certificates
    folder: Path

    def credentials(self, password: str) -> Path:
        path = self.folder / f"credentials-{password}.txt"
        path.write_text(f"station\n{password}\n")
        return path


@pytest.fixture(scope="module")
def secured(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Secured]:
    folder = tmp_path_factory.mktemp("secured")
    certs = folder / "certs"
    made = make_certificates(certs)
    stranger = make_certificates(folder / "stranger")
    users = folder / "users.txt"
    users.write_text("station:s3cret-drive\n")
    with drive_sim(folder, "--generate-cert", str(certs), "--users", str(users)) as sim:
        yield Secured(sim, made, stranger, folder)


def test_an_encrypted_link_with_a_password_works(secured: Secured) -> None:
    made = secured.made
    assert application_uri(made.client_certificate) == STATION_URI
    config = drive_config(
        secured.sim.url, certificate=made.client_certificate, private_key=made.client_key,
        server_certificate=made.server_certificate,
        credentials=secured.credentials("s3cret-drive"),
    )  # fmt: skip
    drive = OpcUaDrive(config)
    try:
        assert drive.wait_connected(20.0) is not None, drive.link()
        assert drive.link() is None
    finally:
        drive.close()


@pytest.mark.parametrize("case", ["wrong password", "unencrypted", "untrusted station"])
def test_a_secured_drive_controller_refuses_what_it_does_not_trust(
    secured: Secured, case: str
) -> None:
    made = secured.made
    if case == "unencrypted":
        config = drive_config(secured.sim.url)
    else:
        mine = secured.stranger if case == "untrusted station" else made
        password = "wrong" if case == "wrong password" else "s3cret-drive"
        config = drive_config(
            secured.sim.url, certificate=mine.client_certificate, private_key=mine.client_key,
            server_certificate=made.server_certificate,
            credentials=secured.credentials(password),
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
