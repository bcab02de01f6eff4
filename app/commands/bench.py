"""`emma bench`: run the benchmarks in bench/, each in its own process, and gather their JSON."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

BENCH_DIR = Path(__file__).resolve().parents[2] / "bench"


def available() -> list[str]:
    """Names of the benchmarks (bench/NAME.py), sorted."""
    if not BENCH_DIR.is_dir():
        return []
    return sorted(p.stem for p in BENCH_DIR.glob("*.py") if not p.stem.startswith("_"))


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "bench",
        help="run benchmarks and print their JSON",
        description="Run benchmarks from bench/ (each in a fresh process) and print JSON.",
    )
    parser.add_argument(
        "names", nargs="*", metavar="NAME", help="benchmarks to run (default: all); see --list"
    )
    parser.add_argument("--list", action="store_true", help="list the benchmarks and exit")
    parser.add_argument(
        "--out", type=Path, default=None, help="folder to write NAME.json results into"
    )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    names = available()
    if args.list:
        print("\n".join(names))
        return 0
    unknown = [n for n in args.names if n not in names]
    if unknown:
        print(
            f"emma bench: unknown benchmark {', '.join(unknown)}; available: {', '.join(names)}",
            file=sys.stderr,
        )
        return 2
    results: dict[str, Any] = {}
    failed = False
    for name in args.names or names:
        started = time.perf_counter()
        done = subprocess.run(
            [sys.executable, str(BENCH_DIR / f"{name}.py")],
            capture_output=True,
            text=True,
            cwd=BENCH_DIR.parent,
            check=False,
        )
        if done.returncode != 0:
            failed = True
            print(f"emma bench: {name} failed:\n{done.stderr[-2000:]}", file=sys.stderr)
            continue
        try:
            result = json.loads(done.stdout)
        except json.JSONDecodeError:
            failed = True
            print(f"emma bench: {name} did not print JSON:\n{done.stdout[-2000:]}", file=sys.stderr)
            continue
        results[name] = result
        print(f"emma bench: {name} took {time.perf_counter() - started:.1f} s", file=sys.stderr)
        if args.out is not None:
            args.out.mkdir(parents=True, exist_ok=True)
            (args.out / f"{name}.json").write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(results, indent=2))
    return 1 if failed else 0
