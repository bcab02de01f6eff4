"""`emma users` and `emma audit` as a person uses them: passwords from standard input,
tokens printed once, every change recorded, an edited record caught by `verify`."""

from __future__ import annotations

import io
import sqlite3
from pathlib import Path

import pytest

from app.access.store import AccessStore
from app.cli import main

PASSWORD = "correct horse battery"


def users(data: Path, *args: str, stdin: str = "") -> int:
    return main(["users", "--data", str(data), *args])


def test_users_from_add_to_remove_and_every_change_recorded(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr("sys.stdin", io.StringIO(PASSWORD + "\n"))
    assert users(tmp_path, "add", "ana", "--role", "operator", "--password-stdin") == 0
    assert users(tmp_path, "add", "scada", "--role", "viewer", "--no-password") == 0
    assert users(tmp_path, "token", "scada", "--label", "plant") == 0
    token = capsys.readouterr().out.strip().splitlines()[-1]
    assert token.startswith("emma_")
    store = AccessStore(tmp_path / "station.sqlite3")
    assert store.verify_password("ana", PASSWORD) is not None
    found = store.identify_token(token)
    assert found is not None and found[0].role == "viewer"
    store.close()
    assert users(tmp_path, "role", "scada", "operator") == 0
    assert users(tmp_path, "list") == 0
    assert "scada\toperator" in capsys.readouterr().out
    assert users(tmp_path, "remove", "ana") == 0
    assert users(tmp_path, "remove", "ana") == 2
    assert "no user 'ana'" in capsys.readouterr().err
    assert users(tmp_path, "add", "Bad Name", "--role", "viewer", "--no-password") == 2
    assert main(["audit", "--data", str(tmp_path), "list"]) == 0
    listed = capsys.readouterr().out
    for action in (
        '"action": "add"',
        '"action": "token"',
        '"action": "role"',
        '"action": "remove"',
    ):
        assert action in listed
    assert token not in listed  # the token itself is never recorded


def test_audit_verify_catches_an_edited_record(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert users(tmp_path, "add", "vic", "--role", "viewer", "--no-password") == 0
    assert users(tmp_path, "token", "vic") == 0
    assert main(["audit", "--data", str(tmp_path), "verify"]) == 0
    # Two changes, each written ahead (its request) and then its outcome.
    assert "intact: 4 records" in capsys.readouterr().out
    db = sqlite3.connect(tmp_path / "station.sqlite3")
    db.execute("UPDATE audit SET user='mallory' WHERE seq=1")
    db.commit()
    assert main(["audit", "--data", str(tmp_path), "verify"]) == 1
    assert "record 1 was changed" in capsys.readouterr().err
    assert main(["audit", "--data", str(tmp_path / "none"), "verify"]) == 2
