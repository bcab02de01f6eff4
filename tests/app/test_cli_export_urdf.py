"""`emma export-urdf PATH`: writes a loadable URDF, refuses a bad path with a clear message."""

from __future__ import annotations

from pathlib import Path

import pytest
import yourdfpy

from app.cli import main


def test_export_urdf_writes_a_file_that_yourdfpy_loads(tmp_path: Path) -> None:
    path = tmp_path / "emma.urdf"
    assert main(["export-urdf", str(path)]) == 0
    robot = yourdfpy.URDF.load(str(path), load_meshes=False, build_collision_scene_graph=False)
    assert robot.validate()
    assert "metres" in path.read_text()


def test_export_urdf_in_feet_says_so_in_the_file(tmp_path: Path) -> None:
    path = tmp_path / "emma_ft.urdf"
    assert main(["export-urdf", str(path), "--units", "ft"]) == 0
    assert "Lengths in feet" in path.read_text()


def test_export_urdf_dash_writes_to_standard_output(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["export-urdf", "-"]) == 0
    assert capsys.readouterr().out.startswith('<?xml version="1.0"?>\n<robot name="emma">')


@pytest.mark.parametrize(
    ("relative", "message"),
    [
        ("missing/emma.urdf", "does not exist; create it first"),
        (".", "is a folder; give a file name"),
        ("plain/emma.urdf", "is a file, not a folder"),
    ],
)
def test_export_urdf_refuses_a_bad_path_with_a_clear_message(
    tmp_path: Path, relative: str, message: str
) -> None:
    (tmp_path / "plain").write_text("")
    with pytest.raises(SystemExit) as stop:
        main(["export-urdf", str(tmp_path / relative)])
    assert str(stop.value).startswith("emma export-urdf: cannot write ")
    assert message in str(stop.value)


def test_export_urdf_rejects_unknown_units(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as stop:
        main(["export-urdf", "x.urdf", "--units", "inch"])
    assert stop.value.code == 2
    assert "invalid choice: 'inch'" in capsys.readouterr().err
