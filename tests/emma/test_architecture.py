"""The shape of `emma`: folders in layers, no import circles, nothing of the web.

Every import in `emma/` is read from the source (those inside functions and under
`TYPE_CHECKING` too) and checked against the layers below: a module may import its own
folder and the folders below it, never one above; the folders' faces (`emma/X/__init__.py`)
are for users, so no module inside `emma` imports a name through one; no import circle,
even inside a folder; and no web framework or `app` module anywhere.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

EMMA = Path(__file__).resolve().parents[2] / "emma"

LAYERS: tuple[tuple[str, ...], ...] = (
    ("errors",),
    ("arm", "validate"),  # validate's finiteness check is a compiled loop of arm._kernels
    ("drive",),
    ("tables",),
    ("world",),
    ("training",),
    ("ik",),
    ("motion",),
    ("control",),
)
"""emma's parts from the bottom up: a part imports only its own layer and those below."""

FORBIDDEN = ("app", "viser", "fastapi", "uvicorn", "starlette")
"""Top-level packages `emma` never imports: the web lives in `app/`."""


def _layer(module: str) -> int | None:
    """The layer of `emma.<part>...` (None for `emma` itself, the package's face)."""
    parts = module.split(".")
    if len(parts) < 2:
        return None
    for level, names in enumerate(LAYERS):
        if parts[1] in names:
            return level
    raise AssertionError(f"{module}: in no layer; add its folder to LAYERS")


def _imports(module: str, source: str, modules: set[str]) -> list[tuple[int, str]]:
    """(line, imported module) of every import in `source`; `from pkg import sub` counts as
    an import of the submodule, `from pkg import name` as one of the package's face."""
    found = []
    package = module if f"{module}.__init__" in modules else module.rpartition(".")[0]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, *([base] if base else [])])
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                found.append((node.lineno, sub if sub in modules else base))
    return found


def problems(sources: dict[str, str]) -> list[str]:
    """What breaks the rules in `sources` ({module: source}, packages as `pkg.__init__`)."""
    modules = {m.removesuffix(".__init__") for m in sources} | set(sources)
    found: list[str] = []
    graph: dict[str, set[str]] = {}
    for module, source in sources.items():
        name = module.removesuffix(".__init__")
        edges = graph.setdefault(name, set())
        for line, target in _imports(name, source, modules):
            where = f"{name} (line {line}) imports {target}"
            if target.split(".")[0] in FORBIDDEN:
                found.append(f"{where}: emma never imports the web or the app")
            if target.split(".")[0] != "emma" or target == name:
                continue
            edges.add(target)
            if name == "emma" or (module.endswith("__init__") and target.startswith(f"{name}.")):
                continue  # a face re-exports what lies under it
            if f"{target}.__init__" in sources:
                found.append(f"{where}: a face; import the module that defines the name")
                continue
            low, high = _layer(target), _layer(name)
            if low is not None and high is not None and low > high:
                found.append(f"{where}: up the layers ({LAYERS[low]} is above {LAYERS[high]})")
    found += [f"import circle: {' -> '.join(c)}" for c in _circles(graph)]
    return found


def _circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One cycle per strongly connected part of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    parts: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            part = []
            while True:
                top = stack.pop()
                part.append(top)
                if top == node:
                    break
            if len(part) > 1:
                parts.append(sorted(part))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return [[*part, part[0]] for part in parts]


def emma_sources() -> dict[str, str]:
    out = {}
    for path in sorted(EMMA.rglob("*.py")):
        relative = path.relative_to(EMMA.parent).with_suffix("")
        out[".".join(relative.parts)] = path.read_text()
    return out


def test_the_tests_import_the_packages_not_their_test_folders() -> None:
    # tests/emma and tests/app are folders without __init__.py: were tests/ on the import
    # path (a conftest.py there puts it), `import emma` would find that folder instead.
    import app
    import emma

    assert emma.__file__ is not None and Path(emma.__file__).parent == EMMA
    assert app.__file__ is not None and Path(app.__file__).parent == EMMA.parent / "app"


def test_emma_keeps_its_layers_and_has_no_circle() -> None:
    sources = emma_sources()
    assert "emma.arm.kinematics" in sources and "emma.control.controller" in sources
    assert problems(sources) == []


@pytest.mark.parametrize(
    ("module", "source", "expected"),
    [
        ("emma.arm.spec", "from emma.control.clock import FakeClock", "up the layers"),
        ("emma.tables.grid", "def f():\n    from emma.ik import table_ik", "up the layers"),
        (
            "emma.arm.spec",
            "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
            "    from emma.motion.limiter import Limiter",
            "up the layers",
        ),
        ("emma.motion.paths", "import fastapi", "never imports the web"),
        ("emma.arm.urdf", "from app.station import Station", "never imports the web"),
        ("emma.motion.paths", "from emma.arm import Model", "a face"),
        ("emma.arm.kinematics", "from emma.arm.model import Model", "import circle"),
    ],
)
def test_the_check_finds_what_breaks_the_rules(module: str, source: str, expected: str) -> None:
    sources = emma_sources()
    assert problems(sources) == []
    sources[module] = sources[module] + "\n" + source + "\n"
    found = problems(sources)
    assert any(expected in line for line in found), found


# Run in a fresh interpreter: this test process may have imported the app already.
PROBE = """
import importlib, json, pkgutil, sys
import emma
names = [m.name for m in pkgutil.walk_packages(emma.__path__, "emma.")]
for name in names:
    importlib.import_module(name)
loaded = sorted({m.split(".")[0] for m in sys.modules} & set(json.loads(sys.argv[1])))
print(json.dumps({"modules": names, "web": loaded}))
"""


def test_importing_all_of_emma_pulls_in_no_web_framework() -> None:
    result = subprocess.run(
        [sys.executable, "-c", PROBE, json.dumps(FORBIDDEN)],
        capture_output=True,
        text=True,
        check=True,
    )
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert "emma.arm.kinematics" in report["modules"] and "emma.control.warmup" in report["modules"]
    assert report["web"] == [], f"emma imports {report['web']}; only app/ may"
