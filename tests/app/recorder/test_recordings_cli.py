"""`emma recordings list` and `cut`, run in process on recordings the recorder made: each
file's times, states and size, the folder's total against its cap; a window cut into a
new file; every refusal an exit 2 that says what is wrong and what is allowed."""

from __future__ import annotations

import json
from datetime import timedelta
from pathlib import Path

import pytest
from test_recording_read import _cut_short, _recorded, _rotated

from app.cli import main
from app.commands.recordings import iso
from app.recorder.read import about, log_time_of, messages


@pytest.fixture
def data(tmp_path: Path) -> Path:
    """A data folder whose recordings are a whole file and, after it, one cut short."""
    folder = tmp_path / "data" / "recordings"
    (whole,) = _recorded(folder, chunk_bytes=4_000)
    _cut_short(whole, folder / "emma-29991231T235959.999Z.mcap")
    return tmp_path / "data"


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(["recordings", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_list_says_each_file_and_the_share_of_the_cap(
    data: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("EMMA_RECORDING_MAX_GB", "0.001")
    code, out, _ = _run(capsys, "list", "--data", str(data))
    whole, short = (about(p) for p in sorted((data / "recordings").iterdir()))
    first, second, total = out.splitlines()
    assert code == 0 and first.startswith(whole.name) and f"{whole.states} states" in first
    assert iso(whole.start) in first and iso(whole.end) in first  # type: ignore[arg-type]
    assert "cut short" not in first and "cut short" in second and second.startswith(short.name)
    size_mb = (whole.bytes + short.bytes) / 1e6
    assert total.startswith(f"2 files, {size_mb:.1f} MB of the 0.001 GB cap")
    assert f"({100 * (whole.bytes + short.bytes) / 1e6:.1f} % used; EMMA_RECORDING_MAX_GB)" in total


def test_list_as_json(data: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "list", "--json", "--data", str(data))
    document = json.loads(out)
    whole, short = (about(p) for p in sorted((data / "recordings").iterdir()))
    assert code == 0 and [f["name"] for f in document["files"]] == [whole.name, short.name]
    first = document["files"][0]
    assert first == {
        "name": whole.name,
        "bytes": whole.bytes,
        "start": iso(whole.start),  # type: ignore[arg-type]
        "end": iso(whole.end),  # type: ignore[arg-type]
        "duration_s": (whole.end - whole.start).total_seconds(),  # type: ignore[operator]
        "messages": whole.messages,
        "states": whole.states,
        "complete": True,
    }
    assert document["files"][1]["complete"] is False
    assert document["total_bytes"] == whole.bytes + short.bytes
    assert document["cap_bytes"] == 10 * 10**9
    assert document["share"] == document["total_bytes"] / document["cap_bytes"]


def test_list_of_a_station_that_never_recorded(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, _ = _run(capsys, "list", "--data", str(tmp_path))
    assert code == 0 and "0 files, 0.0 MB of the 10 GB cap (0.0 % used" in out


def test_cut_writes_the_window_of_several_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    kept = _rotated(tmp_path / "data" / "recordings")
    start, end = about(kept[0]).start, about(kept[-1]).end
    assert start is not None and end is not None
    since, until = start + timedelta(milliseconds=50), end - timedelta(milliseconds=50)
    out = tmp_path / "incident.mcap"
    code, printed, _ = _run(
        capsys, "cut", "--since", iso(since), "--until", iso(until), "--out", str(out),
        "--data", str(tmp_path / "data"),
    )  # fmt: skip
    every = sorted((at for p in kept for _, at, _ in messages(p)))
    inside = [at for at in every if log_time_of(since) <= at <= log_time_of(until) + 999]
    got = [at for _, at, _ in messages(out)]
    assert code == 0 and got == inside and 0 < len(got) < len(every)
    assert printed.strip() == (
        f"wrote {len(got)} messages from {iso(since)} to {iso(until)} (UTC) to {out}"
    )


def test_a_time_without_a_zone_is_utc(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    kept = _rotated(tmp_path / "data" / "recordings")
    start, end = about(kept[0]).start, about(kept[-1]).end
    assert start is not None and end is not None
    outs = []
    for suffix, shift in (("Z", timedelta(0)), ("", timedelta(0)), ("+01:00", timedelta(hours=1))):
        out = tmp_path / f"window{len(outs)}.mcap"
        since = (start + shift).replace(tzinfo=None).isoformat() + suffix
        until = (end + shift).replace(tzinfo=None).isoformat() + suffix
        argv = ["cut", "--since", since, "--until", until, "--out", str(out)]
        assert _run(capsys, *argv, "--data", str(tmp_path / "data"))[0] == 0
        outs.append(list(messages(out)))
    assert outs[0] == outs[1] == outs[2] and outs[0]


def _refusal(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    code, out, err = _run(capsys, "cut", *argv)
    assert code == 2 and out == "" and err.startswith("emma recordings: "), (code, out, err)
    return err


def test_cut_refuses_what_it_cannot_do_and_says_what_it_can(
    data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    whole = about(sorted((data / "recordings").iterdir())[0])
    assert whole.start is not None and whole.end is not None
    since, until = iso(whole.start), iso(whole.end)
    out = tmp_path / "out.mcap"
    where = ("--data", str(data))

    err = _refusal(capsys, "--since", "yesterday", "--until", until, "--out", str(out), *where)
    assert "--since 'yesterday' is not an ISO 8601 time" in err and "without a zone is UTC" in err
    err = _refusal(capsys, "--since", until, "--until", since, "--out", str(out), *where)
    assert f"--since {until} is not before --until {since}" in err
    err = _refusal(capsys, "--since", since, "--until", until, "--out", str(out),
                   "--data", str(tmp_path / "elsewhere"))  # fmt: skip
    assert f"no recordings folder {tmp_path / 'elsewhere' / 'recordings'}" in err
    assert "--data" in err
    before = (whole.start - timedelta(days=1), whole.start - timedelta(hours=1))
    err = _refusal(capsys, "--since", iso(before[0]), "--until", iso(before[1]),
                   "--out", str(out), *where)  # fmt: skip
    assert f"no message from {iso(before[0])} to {iso(before[1])}" in err
    assert f"the recordings cover {since} to " in err
    assert not out.exists()
    out.write_bytes(b"an engineer's file")
    err = _refusal(capsys, "--since", since, "--until", until, "--out", str(out), *where)
    assert f"{out} exists: a cut never overwrites a file" in err
    assert out.read_bytes() == b"an engineer's file"
    nowhere = tmp_path / "no-such-folder" / "cut.mcap"
    err = _refusal(capsys, "--since", since, "--until", until, "--out", str(nowhere), *where)
    assert f"the folder of --out, {nowhere.parent}, does not exist" in err
    assert not nowhere.parent.exists()


def test_the_gaps_between_recordings_are_said(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "data" / "recordings"
    (first,) = (about(p) for p in _recorded(folder))
    # The station run again a day later.
    again = _recorded(folder, wall_offset_s=1.8e9 + 86_400)
    (second,) = (about(p) for p in again if p.name > first.name)
    assert first.end is not None and second.start is not None
    gap = first.end + timedelta(hours=1), first.end + timedelta(hours=2)
    out = tmp_path / "gap.mcap"
    err = _refusal(capsys, "--since", iso(gap[0]), "--until", iso(gap[1]), "--out", str(out),
                   "--data", str(tmp_path / "data"))  # fmt: skip
    assert (
        f"the recordings cover {iso(first.start)} to {iso(first.end)}, "  # type: ignore[arg-type]
        f"{iso(second.start)} to {iso(second.end)}"  # type: ignore[arg-type]
    ) in err
