"""A replay never commands: its code imports nothing that reaches the station, the
controller or a command path, and a replay built and played in a fresh interpreter makes
no controller, starts no process and opens no socket but viser's.

Every import of `app/replay/` and `app/commands/replay.py` is read from the source (those
inside functions and under `TYPE_CHECKING` too); then a fresh interpreter imports the
replay, builds one on a recording and plays it, and reports what it loaded and opened.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest
from _recordings import record_session

REPO = Path(__file__).resolve().parents[3]
SOURCES = [*sorted((REPO / "app" / "replay").glob("*.py")), REPO / "app/commands/replay.py"]

COMMANDING = (
    "app.station",
    "app.control",
    "app.api",
    "app.door",
    "app.drive",
    "app.client",
    "app.jobs",
    "app.worker",
    "app.pool",
    "app.worlds",
    "app.listeners",
    "app.ui._server",
    "app.ui._commands",
    "app.ui._control",
    "app.ui._world",
    "app.ui._gateway",
    "app.ui._admission",
    "app.ui._liveness",
    "app.ui._gripper",
    "app.commands.serve",
    "app.commands.estop",
)
"""What runs, reaches or commands the arm: the station and its parts, the controller's
process and client, the API, the door, the drive link, the UI's command path."""
NEVER_DIRECTLY = ("emma.control.controller", "emma.control.robotic", "emma.drive", "app.ui")
"""Never imported by the replay's own code: the controller and the drives (`emma.control`'s
face loads the Controller class beside `ControllerState`, but nothing makes one), and the
UI's face (its server)."""


def _is_module(name: str) -> bool:
    path = REPO.joinpath(*name.split("."))
    return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


def _imports(source: str) -> list[tuple[int, str]]:
    """(line, module) of every import in `source`: `from pkg import sub` counts as an
    import of the submodule, `from pkg import name` as one of the package (its face)."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = "." * node.level + (node.module or "")
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                found.append((node.lineno, sub if _is_module(sub) else base))
    return found


def _reaches(module: str, prefixes: tuple[str, ...]) -> bool:
    return any(module == p or module.startswith(f"{p}.") for p in prefixes)


def problems(sources: dict[str, str]) -> list[str]:
    """The imports of `sources` ({file: source}) that reach what commands."""
    found = []
    for name, source in sources.items():
        for line, module in _imports(source):
            if module.startswith("."):
                found.append(f"{name} (line {line}): a relative import ({module})")
            elif (
                _reaches(module, COMMANDING)
                or _reaches(module, NEVER_DIRECTLY[:-1])
                or module == "app.ui"  # the face (its server); `app.ui._scene` is drawn from
            ):
                found.append(f"{name} (line {line}) imports {module}")
    return found


def _sources() -> dict[str, str]:
    return {str(path.relative_to(REPO)): path.read_text() for path in SOURCES}


def test_the_replay_imports_nothing_that_reaches_the_station_or_the_controller() -> None:
    sources = _sources()
    assert "app/replay/server.py" in sources and "app/commands/replay.py" in sources
    assert problems(sources) == []


@pytest.mark.parametrize(
    "line",
    [
        "from app.station import Station",
        "import app.control.client",
        "from app.control import commands",
        "from app.api.main import create_app",
        "def f():\n    from app.ui._commands import _Commands",
        "from app.ui import start_ui",
        "from emma.control.controller import Controller",
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from app.station import Station",
    ],
)
def test_the_check_finds_an_import_that_reaches_what_commands(line: str) -> None:
    sources = _sources()
    sources["app/replay/server.py"] += "\n" + line + "\n"
    assert problems(sources), line


# Run in a fresh interpreter: this test process may have imported the station already.
PROBE = r"""
import gc, json, os, sys, time
from pathlib import Path

from app.replay import ReplayApp, open_recording
import app.commands.replay

recording = open_recording(Path(sys.argv[1]))
app = ReplayApp(recording, port=0)
app.set_speed(10.0)
app.play()
time.sleep(0.5)
app.step(-3)
app.jump(("estop", "stop"), forward=False)
app.set_speed(1.0)
app.play()
time.sleep(0.5)


def sockets():
    mine = set()
    for fd in os.listdir("/proc/self/fd"):
        try:
            link = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            continue
        if link.startswith("socket:["):
            mine.add(link[8:-1])
    inet, unix = [], []
    for table in ("tcp", "tcp6", "udp", "udp6"):
        try:
            lines = open(f"/proc/self/net/{table}").read().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            cells = line.split()
            if cells[9] in mine:
                local, remote = (int(cells[k].split(":")[1], 16) for k in (1, 2))
                inet.append([table, local, remote])
    for line in open("/proc/self/net/unix").read().splitlines()[1:]:
        cells = line.split()
        if cells[6] in mine:
            unix.append(cells[7] if len(cells) > 7 else "")
    return inet, unix


children = []
for task in os.listdir("/proc/self/task"):
    with open(f"/proc/self/task/{task}/children") as f:
        children += f.read().split()
controller = sys.modules.get("emma.control.controller")
made = [o for o in gc.get_objects() if controller and isinstance(o, controller.Controller)]
inet, unix = sockets()
report = {
    "port": app.port,
    "frames": app.frames,
    "commanding": sorted(m for m in sys.modules if m.startswith(tuple(json.loads(sys.argv[2])))),
    "children": children,
    "controllers": len(made),
    "inet": inet,
    "unix_paths": [p for p in unix if p],
}
app.stop()
recording.close()
print(json.dumps(report))
"""


def test_a_replay_built_and_played_has_no_controller_no_process_and_only_vipers_socket(
    tmp_path: Path,
) -> None:
    session = record_session(tmp_path)
    result = subprocess.run(
        [sys.executable, "-c", PROBE, str(session.path), json.dumps(COMMANDING)],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
        cwd=REPO,
    )
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report["frames"] > 5  # it played
    assert report["commanding"] == [], f"the replay loaded {report['commanding']}"
    assert report["controllers"] == 0 and report["children"] == []
    assert report["inet"], "viser's socket is seen"
    assert all(port == report["port"] for _, port, _ in report["inet"]), report["inet"]
    assert report["unix_paths"] == []
