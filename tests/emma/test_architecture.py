"""`emma` knows nothing of the web: importing all of it pulls in no web framework."""

from __future__ import annotations

import json
import subprocess
import sys

FORBIDDEN = ("viser", "fastapi", "uvicorn", "starlette")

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


def test_emma_never_imports_a_web_framework() -> None:
    result = subprocess.run(
        [sys.executable, "-c", PROBE, json.dumps(FORBIDDEN)],
        capture_output=True,
        text=True,
        check=True,
    )
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert "emma.kinematics" in report["modules"] and "emma.urdf" in report["modules"]
    assert report["web"] == [], f"emma imports {report['web']}; only app/ may"
