"""The `emma` command's parser: a sub-command imports only its own module (`emma estop`
must not wait for the station, the trainer and the plots to import), and the whole parser
still lists and refuses as before."""

from __future__ import annotations

import subprocess
import sys

import pytest

from app.cli import COMMANDS, build_parser, command_of


@pytest.mark.parametrize(
    ("argv", "module"),
    [
        (["estop", "--url", "x"], "estop"),
        (["drive-sim", "--port", "1"], "drive_sim"),
        (["export-urdf", "arm.urdf"], "export_urdf"),
        (["--help"], None),
        ([], None),
        (["nonsense"], None),
        (["drive_sim"], None),
    ],
)
def test_the_command_is_the_first_word(argv: list[str], module: str | None) -> None:
    assert command_of(argv) == module


def test_the_whole_parser_lists_every_command() -> None:
    text = build_parser().format_help()
    for name in COMMANDS:
        assert name.replace("_", "-") in text


def test_emma_estop_imports_neither_the_station_nor_the_trainer() -> None:
    probe = (
        "import sys\n"
        "from app.cli import build_parser, command_of\n"
        "words = ['estop', '--help']\n"
        "build_parser(command_of(words))\n"
        "heavy = [m for m in ('app.station', 'emma.training', 'uvicorn', 'matplotlib') "
        "if m in sys.modules]\n"
        "assert not heavy, heavy\n"
    )
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


def test_an_unknown_command_is_refused_naming_the_allowed_ones(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from app.cli import main

    with pytest.raises(SystemExit) as exit_:
        main(["nonsense"])
    assert exit_.value.code == 2
    said = capsys.readouterr().err
    assert "invalid choice: 'nonsense'" in said and "'estop'" in said and "'serve'" in said
