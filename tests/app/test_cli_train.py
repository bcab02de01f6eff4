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
