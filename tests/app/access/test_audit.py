"""The audit trail: records of every kind, the hash chain and what verify finds."""

from __future__ import annotations

import sqlite3
from pathlib import Path

from app.access.audit import AuditTrail, to_csv
from app.access.roles import Identity

ANA = Identity("ana", "operator", "session", "browser-1")


def filled(tmp_path: Path, n: int = 5) -> AuditTrail:
    trail = AuditTrail(tmp_path)
    for i in range(n):
        trail.record("joints", ANA, "ui", {"stage1_pitch": 10.0 + i})
    trail.record("reset", ANA, "rest", outcome="refused", reason="the arm is still stopping")
    assert trail.flush()
    return trail


def test_records_keep_who_what_where_and_the_outcome(tmp_path: Path) -> None:
    trail = filled(tmp_path)
    newest = trail.query(limit=1)[0]
    assert (newest.kind, newest.user, newest.role, newest.client, newest.source) == (
        "reset",
        "ana",
        "operator",
        "browser-1",
        "rest",
    )
    assert newest.outcome == "refused" and newest.reason == "the arm is still stopping"
    joints = trail.query(kind="joints", newest_first=False)
    assert [r.params["stage1_pitch"] for r in joints] == [10.0, 11.0, 12.0, 13.0, 14.0]
    assert trail.query(user="bob") == []
    assert trail.query(since="2999-01-01") == []
    text = to_csv(joints)
    assert text.splitlines()[0].startswith("seq,at,user,role,client,source,kind,params")
    assert len(text.splitlines()) == 6
    assert trail.verify().ok and trail.verify().records == 6
    trail.close()


def test_an_edited_record_is_found(tmp_path: Path) -> None:
    filled(tmp_path).close()
    db = sqlite3.connect(tmp_path / "station.sqlite3")
    db.execute("UPDATE audit SET user='bob' WHERE seq=3")
    db.commit()
    result = AuditTrail(tmp_path).verify()
    assert not result.ok and result.first_bad_seq == 3 and "changed" in str(result.problem)


def test_a_deleted_record_and_a_deleted_tail_are_found(tmp_path: Path) -> None:
    filled(tmp_path).close()
    db = sqlite3.connect(tmp_path / "station.sqlite3")
    db.execute("DELETE FROM audit WHERE seq=2")
    db.commit()
    result = AuditTrail(tmp_path).verify()
    assert not result.ok and "record 2 is missing" in str(result.problem)
    db.execute("DELETE FROM audit WHERE seq>=2")
    db.commit()
    result = AuditTrail(tmp_path).verify()
    assert not result.ok and "removed from its end" in str(result.problem)


def test_a_reopened_trail_goes_on_with_the_chain(tmp_path: Path) -> None:
    filled(tmp_path).close()
    trail = AuditTrail(tmp_path)
    trail.record("mode", ANA, "cli", {"mode": "stopped"})
    assert trail.flush()
    assert trail.verify().ok and trail.verify().records == 7
    trail.close()
