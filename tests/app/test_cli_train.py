"""`emma train` writes to the data folder, and overwrites a table only with --force."""

from __future__ import annotations

from pathlib import Path

import pytest

from app.cli import main
from app.settings import COMMITTED_TABLES_DIR

SMALL = ["--spacing", "7", "--setting", "coevolution_passes=5", "--quiet"]


def test_train_writes_to_the_data_folder_and_overwrites_only_with_force(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = tmp_path / "data"
    assert main(["train", *SMALL, "--data", str(data), "--output", "small"]) == 0
    written = data / "tables" / "small.npz"
    assert written.exists()
    stamp = written.stat().st_mtime_ns
    with pytest.raises(SystemExit) as refused:
        main(["train", *SMALL, "--data", str(data), "--output", "small"])
    assert refused.value.code == 2
    assert "an existing table; add --force" in capsys.readouterr().err
    assert written.stat().st_mtime_ns == stamp
    assert main(["train", *SMALL, "--data", str(data), "--output", "small", "--force"]) == 0
    assert written.stat().st_mtime_ns != stamp


def test_a_table_trained_without_an_output_is_listed_by_a_station_on_its_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from app.settings import Settings
    from app.station import Station
    from emma.control.clock import FakeClock

    data = tmp_path / "data"
    assert main(["train", *SMALL, "--data", str(data)]) == 0
    with Station(Settings(data=data), clock=FakeClock()) as station:
        listed = {entry.name: entry.source for entry in station.tables.entries()}
    assert listed.get("plane") == "trained", listed
    # A committed table's name would hide the trained one: refused, saying why.
    with pytest.raises(SystemExit) as refused:
        main(["train", *SMALL, "--data", str(data), "--output", "default"])
    assert refused.value.code == 2 and "is committed" in capsys.readouterr().err


def test_train_never_writes_into_the_committed_tables_by_default(
    capsys: pytest.CaptureFixture[str],
) -> None:
    committed = COMMITTED_TABLES_DIR / "default.npz"
    before = committed.stat().st_mtime_ns
    for output in (committed, COMMITTED_TABLES_DIR / "new.npz"):
        with pytest.raises(SystemExit) as refused:
            main(["train", *SMALL, "--output", str(output)])
        assert refused.value.code == 2
        assert "a committed table; add --force" in capsys.readouterr().err
    assert committed.stat().st_mtime_ns == before
    assert not (COMMITTED_TABLES_DIR / "new.npz").exists()


def test_train_retrains_a_world_table_incrementally_after_a_pipe_moves(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from emma.tables.table import load_table
    from emma.world.file import load_world, save_world

    repo = COMMITTED_TABLES_DIR.parent
    example = repo / "worlds" / "example-tank.toml"
    world = load_world(example)
    moved = world.with_object(world.object("transfer-pipe").moved((2.0, 0.0, 0.0)))
    (tmp_path / "example-waste.stl").write_bytes(
        (repo / "worlds" / "example-waste.stl").read_bytes()
    )
    save_world(moved, tmp_path / "moved.toml")
    out = tmp_path / "moved.npz"
    args = ["train", "--grid", "volume", "--world", str(tmp_path / "moved.toml"), "--quiet"]
    args += ["--from-table", str(COMMITTED_TABLES_DIR / "example-tank.npz")]
    args += ["--from-world", str(example), "--output", str(out)]
    assert main(args) == 0
    err = capsys.readouterr().err
    assert "incremental:" in err and "retrained against" in err
    table = load_table(out, load_world(tmp_path / "moved.toml").model())  # fits the new world
    assert table.meta["incremental"]["retrained"] > 0
    # Without the world it was trained in, the old table is refused, saying why.
    alone = ["train", "--grid", "volume", "--world", str(tmp_path / "moved.toml"), "--quiet"]
    alone += ["--from-table", str(COMMITTED_TABLES_DIR / "example-tank.npz")]
    with pytest.raises(SystemExit, match="trained for another world"):
        main([*alone, "--output", str(tmp_path / "x.npz")])


def test_train_spreads_a_volume_grid_over_a_local_pool_with_the_inline_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import numpy as np

    from emma.tables.table import load_table

    data = tmp_path / "data"
    ring = ["--grid", "volume", *SMALL, "--tile-nodes", "150", "--data", str(data)]
    assert main(["train", *ring, "--backend", "local", "--workers", "2", "--output", "a"]) == 0
    assert main(["train", *ring, "--backend", "inline", "--output", "b"]) == 0
    a, b = (load_table(data / "tables" / f"{n}.npz") for n in "ab")
    assert np.array_equal(a.q10, b.q10) and a.meta["tiling"]["tiles"] > 1
    assert a.meta["tiling"]["backend"] == {"kind": "local", "workers": 2}


@pytest.mark.parametrize(
    ("options", "words"),
    [
        (["--backend", "gpu"], "invalid choice: 'gpu'"),
        (["--workers", "0"], "workers must be a whole number in 1 .. 1024"),
        (["--address", "auto"], "an address is for the ray backend only"),
        (["--tile-nodes", "3"], "tile_nodes must be a whole number in 64"),
    ],
)
def test_train_refuses_a_bad_backend_saying_what_is_allowed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], options: list[str], words: str
) -> None:
    data = tmp_path / "data"
    with pytest.raises(SystemExit) as refused:
        main(["train", "--grid", "volume", *SMALL, *options, "--data", str(data), "--output", "x"])
    assert refused.value.code not in (0, None)
    assert words in capsys.readouterr().err + str(refused.value.code)
    assert not (data / "tables" / "x.npz").exists()


def test_an_output_that_cannot_be_written_is_refused_before_training(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import app.commands.train as train_command

    def no_training(*args: object, **kwargs: object) -> None:
        raise AssertionError("trained although the output cannot be written")

    monkeypatch.setattr(train_command, "train_tiled", no_training)
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    with pytest.raises(SystemExit) as refused:
        main(["train", *SMALL, "--output", str(blocker / "table.npz")])
    assert refused.value.code == 2
    err = capsys.readouterr().err
    assert f"cannot write a table to {blocker / 'table.npz'}" in err
    assert "choose another --output" in err


def test_a_table_that_cannot_be_saved_says_so_and_leaves_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import app.commands.train as train_command

    def disk_full(*args: object, **kwargs: object) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(train_command, "save_table", disk_full)
    target = tmp_path / "table.npz"
    with pytest.raises(SystemExit) as failed:
        main(["train", *SMALL, "--output", str(target)])
    assert "could not be written to" in str(failed.value.code)
    assert "No space left on device" in str(failed.value.code)
    assert not target.exists()
