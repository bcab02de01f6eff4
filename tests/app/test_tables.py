"""The table registry: names, the two folders, loading checks, pictures."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from app.errors import InvalidTableNameError, TableNameTakenError, UnknownTableError
from app.tables import TableRegistry, check_table_name
from emma import default_model
from emma.errors import TableError


@pytest.mark.parametrize("name", ["default", "coarse_2", "A-1", "x" * 64])
def test_plain_names_are_accepted(name: str) -> None:
    assert check_table_name(name) == name


@pytest.mark.parametrize(
    "name", ["", "../x", "a/b", "a\\b", ".hidden", "a.npz", "a b", "-a", "_a", "x" * 65, "é"]
)
def test_path_like_and_odd_names_are_refused(name: str) -> None:
    with pytest.raises(InvalidTableNameError, match="not allowed"):
        check_table_name(name)


def test_registry_lists_committed_then_trained_tables(
    committed_tables: Path, tmp_path: Path
) -> None:
    trained = tmp_path / "trained"
    trained.mkdir()
    shutil.copy(committed_tables / "default.npz", trained / "mine.npz")
    shutil.copy(committed_tables / "default.npz", trained / "default.npz")  # shadowed
    (trained / "bad name.npz").write_bytes(b"")  # not a table name: not listed
    registry = TableRegistry(default_model(), committed_dir=committed_tables, trained_dir=trained)
    entries = [(e.name, e.source) for e in registry.entries()]
    assert entries == [("default", "committed"), ("spare", "committed"), ("mine", "trained")]
    assert registry.entry("default").path == committed_tables / "default.npz"
    with pytest.raises(TableNameTakenError):
        registry.new_table_path("mine")
    assert registry.new_table_path("fresh") == trained / "fresh.npz"
    with pytest.raises(UnknownTableError, match="mine"):
        registry.entry("absent")


def test_loading_is_cached_until_the_file_changes(committed_tables: Path, tmp_path: Path) -> None:
    registry = TableRegistry(default_model(), committed_dir=committed_tables, trained_dir=tmp_path)
    assert registry.load("default") is registry.load("default")
    assert registry.plot_png("default").startswith(b"\x89PNG")


def test_a_corrupt_file_is_a_table_error(committed_tables: Path, tmp_path: Path) -> None:
    (tmp_path / "broken.npz").write_bytes(b"PK\x03\x04 truncated")
    registry = TableRegistry(default_model(), committed_dir=committed_tables, trained_dir=tmp_path)
    with pytest.raises(TableError):
        registry.load("broken")
