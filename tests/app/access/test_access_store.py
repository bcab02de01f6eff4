"""Users, passwords, tokens and sessions in the station's SQLite; the role policy."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

from app.access.roles import ANONYMOUS, Identity, allowed, refusal, require
from app.access.store import AccessStore
from app.errors import AccessDeniedError, SignInRequiredError, UserError

PASSWORD = "correct horse battery"


@pytest.fixture
def store(tmp_path: Path) -> AccessStore:
    return AccessStore(tmp_path / "station.sqlite3")


def test_a_password_signs_in_and_is_stored_only_as_an_argon2_hash(
    store: AccessStore, tmp_path: Path
) -> None:
    store.add_user("ana", "operator", PASSWORD)
    assert store.verify_password("ana", PASSWORD) is not None
    assert store.verify_password("ana", PASSWORD + "x") is None
    assert store.verify_password("nobody", PASSWORD) is None
    stored = (
        sqlite3.connect(tmp_path / "station.sqlite3")
        .execute("SELECT password_hash FROM users")
        .fetchone()[0]
    )
    assert stored.startswith("$argon2id$") and PASSWORD not in stored


@pytest.mark.parametrize(
    ("name", "role", "password", "words"),
    [
        ("Ana", "operator", PASSWORD, "not allowed"),
        ("a/b", "operator", PASSWORD, "not allowed"),
        ("ana", "root", PASSWORD, "viewer, operator, engineer, admin"),
        ("ana", "operator", "short", "at least 10"),
    ],
)
def test_bad_users_are_refused_with_what_is_allowed(
    store: AccessStore, name: str, role: str, password: str, words: str
) -> None:
    with pytest.raises(UserError, match=words):
        store.add_user(name, role, password)


def test_a_token_is_shown_once_and_stored_as_a_hash(store: AccessStore, tmp_path: Path) -> None:
    store.add_user("scada", "operator", None)
    token = store.create_token("scada", label="plant")
    found = store.identify_token(token)
    assert found is not None and found[0].name == "scada"
    assert store.identify_token(token + "x") is None and store.identify_token("nope") is None
    raw = (tmp_path / "station.sqlite3").read_bytes()
    assert token.encode() not in raw
    (info,) = store.tokens("scada")
    store.revoke_token(info.id)
    assert store.identify_token(token) is None
    assert store.verify_password("scada", "") is None  # a token-only user has no password


def test_sessions_end_on_sign_out_password_change_and_removal(store: AccessStore) -> None:
    store.add_user("ana", "engineer", PASSWORD)
    first, second = store.create_session("ana"), store.create_session("ana")
    assert store.identify_session(first) == store.identify_session(second)
    store.end_session(first)
    assert store.identify_session(first) is None and store.identify_session(second) is not None
    store.set_password("ana", PASSWORD + "!")
    assert store.identify_session(second) is None
    third = store.create_session("ana", ttl_s=-1.0)
    assert store.identify_session(third) is None  # expired
    store.create_token("ana")
    store.remove_user("ana")
    assert store.tokens() == [] and store.user("ana") is None
    with pytest.raises(UserError, match="no user"):
        store.set_role("ana", "viewer")


def test_one_policy_with_one_sentence_for_each_refusal() -> None:
    viewer = Identity("vic", "viewer", "session")
    operator = Identity("ana", "operator", "token")
    assert allowed(ANONYMOUS, "estop") and allowed(viewer, "estop")
    assert allowed(viewer, "watch") and not allowed(viewer, "motion")
    assert allowed(operator, "motion") and not allowed(operator, "training")
    assert refusal(viewer, "motion") == (
        "commanding motion needs the role operator or higher; vic is viewer"
    )
    with pytest.raises(AccessDeniedError):
        require(viewer, "reset")
    with pytest.raises(SignInRequiredError, match="sign in first"):
        require(ANONYMOUS, "watch")
