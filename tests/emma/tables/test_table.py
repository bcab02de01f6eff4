"""Table files: round trip, read-only arrays, and refusal of corrupt or foreign files."""

from __future__ import annotations

import dataclasses
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

import emma
from emma import ModelMismatchError, TableError, default_model
from emma.arm.model import Model
from emma.arm.tank import TankConfig
from emma.tables.grid import plane_grid
from emma.tables.table import (
    Reason,
    Table,
    load_table,
    model_meta,
    neighbour_penalty,
    neighbour_step_deg,
    read_table_meta,
    save_table,
)


def small_table(model: Model | None = None) -> Table:
    model = model or default_model()
    grid = plane_grid((15, 18), (1, 4), 1.0, name="small")
    rng = np.random.default_rng(0)
    q10 = rng.uniform(-0.2, 0.2, (*grid.shape, 10))
    q10[..., 0] = 0.0
    reason = np.zeros(grid.shape, np.int8)
    reason[0, 0] = Reason.OUT_OF_REACH
    reached = reason == Reason.REACHED
    return Table(
        grid=grid,
        q10=q10,
        reached=reached,
        error_ft=rng.uniform(0, 0.05, grid.shape),
        penalty=neighbour_penalty(grid, q10, reached),
        reason=reason,
        meta={**model_meta(model), "seed": 3, "profile": {"name": "default"}},
    )


def test_round_trip_keeps_every_array_and_the_metadata(tmp_path: Path) -> None:
    table = small_table()
    path = save_table(table, tmp_path / "small")
    assert path.name == "small.npz"
    loaded = emma.load_table(path, default_model())
    for name in ("q10", "reached", "error_ft", "penalty", "reason"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(table, name))
        assert getattr(loaded, name).dtype == getattr(table, name).dtype
    np.testing.assert_array_equal(loaded.grid.nodes, table.grid.nodes)
    assert loaded.meta["seed"] == 3 and loaded.meta["profile"]["name"] == "default"
    assert loaded.meta["format_version"] == 1
    assert loaded.q.shape == (4, 4, 20)
    assert read_table_meta(path)["grid"]["shape"] == (4, 4)


def test_q_expands_the_couplings_with_the_gripper_closed() -> None:
    table = small_table()
    q = table.q
    np.testing.assert_array_equal(q[..., [4, 6, 8]], np.repeat(table.q10[..., [4]], 3, axis=-1))
    np.testing.assert_array_equal(q[..., [11, 13, 15]], np.repeat(table.q10[..., [7]], 3, axis=-1))
    np.testing.assert_array_equal(q[..., 18:], 0.0)
    np.testing.assert_array_equal(q, default_model().expand(table.q10))


def test_loaded_arrays_and_metadata_are_read_only(tmp_path: Path) -> None:
    loaded = load_table(save_table(small_table(), tmp_path / "t.npz"))
    for array in (loaded.q10, loaded.reached, loaded.error_ft, loaded.penalty, loaded.q):
        with pytest.raises(ValueError):
            array[...] = 0
    with pytest.raises(TypeError):
        loaded.meta["seed"] = 4  # type: ignore[index]
    with pytest.raises(dataclasses.FrozenInstanceError):
        loaded.q10 = np.zeros(3)  # type: ignore[misc]


def test_truncated_file_is_refused(tmp_path: Path) -> None:
    path = save_table(small_table(), tmp_path / "t.npz")
    data = path.read_bytes()
    for cut in (0, 10, len(data) // 2, len(data) - 5):
        path.write_bytes(data[:cut])
        with pytest.raises(TableError):
            load_table(path)


def test_flipped_array_byte_fails_the_checksum(tmp_path: Path) -> None:
    path = save_table(small_table(), tmp_path / "t.npz")
    with zipfile.ZipFile(path) as archive:
        members = {n: archive.read(n) for n in archive.namelist()}
    q10 = bytearray(members["q10.npy"])
    q10[-3] ^= 0x40
    members["q10.npy"] = bytes(q10)
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    with pytest.raises(TableError, match="checksum"):
        load_table(path)


def test_corrupt_bytes_inside_the_zip_are_refused(tmp_path: Path) -> None:
    path = save_table(small_table(), tmp_path / "t.npz")
    data = bytearray(path.read_bytes())
    middle = len(data) // 3
    data[middle : middle + 16] = b"\xff" * 16
    path.write_bytes(bytes(data))
    with pytest.raises(TableError):
        load_table(path)


def test_table_of_another_model_is_refused_naming_the_difference(tmp_path: Path) -> None:
    other = Model(tank=TankConfig(radius_ft=40.0))
    path = save_table(small_table(other), tmp_path / "t.npz")
    with pytest.raises(ModelMismatchError, match=r"tank\.radius_ft"):
        load_table(path, default_model())
    assert load_table(path, other).grid.shape == (4, 4)


def test_foreign_and_future_files_are_refused(tmp_path: Path) -> None:
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, q10=np.zeros(3))
    with pytest.raises(TableError, match="not an EMMA table"):
        load_table(foreign)
    path = save_table(small_table(), tmp_path / "t.npz")
    with zipfile.ZipFile(path) as archive:
        members = {n: archive.read(n) for n in archive.namelist()}
    meta = json.loads(members["meta.json"])
    meta["format_version"] = 99
    members["meta.json"] = json.dumps(meta).encode()
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    with pytest.raises(TableError, match="version 99"):
        load_table(path)
    text = tmp_path / "text.npz"
    text.write_text("hello")
    with pytest.raises(TableError, match="not a readable table"):
        load_table(text)
    with pytest.raises(TableError, match="no table file"):
        load_table(tmp_path / "missing.npz")


def test_missing_array_is_refused(tmp_path: Path) -> None:
    path = save_table(small_table(), tmp_path / "t.npz")
    with zipfile.ZipFile(path) as archive:
        members = {n: archive.read(n) for n in archive.namelist() if n != "penalty.npy"}
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    with pytest.raises(TableError, match="penalty"):
        load_table(path)


def test_failed_write_leaves_the_old_file_and_no_temporary(tmp_path: Path) -> None:
    path = save_table(small_table(), tmp_path / "t.npz")
    before = path.read_bytes()
    bad = dataclasses.replace(small_table(), meta={"seed": 1})
    with pytest.raises(TableError, match="model_hash"):
        save_table(bad, path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.npz"]


def test_neighbour_measures_count_only_reached_neighbours() -> None:
    grid = plane_grid((0, 2), (0, 0), 1.0)
    q10 = np.zeros((3, 1, 10))
    q10[1, 0, 1] = 0.1
    q10[2, 0, 2] = np.radians(30.0)
    active = np.array([[True], [True], [False]])
    penalty = neighbour_penalty(grid, q10, active)
    np.testing.assert_allclose(penalty[:, 0], [0.1, 0.1, 0.0])
    step = neighbour_step_deg(grid, q10, np.ones((3, 1), bool))
    np.testing.assert_allclose(step[:, 0], [np.degrees(0.1), 30.0, 30.0])
