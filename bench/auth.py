"""What access control and the audit trail cost: request latency with them and without,
the cost per command, and the tick period, in one run.

Prints one JSON object. One station (the controller in its own process) serves two apps on
two ports from this process: `create_app(station)` as `emma serve` runs it (Host and Origin
checks, a bearer token looked up per request, the role policy, an audit record per
command), and the same app with the door taken out (a fixed admin identity, no lookup) and
the audit trail replaced by a no-op. Phases alternate between the two, `--repeats` times,
so that the machine's drift falls on both alike:

- `GET /api/v1/state` (a read: the door only) and `PUT /api/v1/speed` (a command through
  the controller: the door, the policy and a record; its answer waits for the next tick,
  0 to 20 ms, so its figure is noisy by nature);
- `command_overhead_us`: inside `Station.command`, the time that is not the command itself
  (policy and `AuditTrail.record`), per command;
- `identify_us`: one token lookup (`Gate.identify`);
- the tick period over the whole run (`/api/v1/controller/timing`).

Goal (issue 12): under 1 ms added per command p99.

    python bench/auth.py [--repeats 5] [--requests 200]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np


def _spread(values: list[float]) -> dict[str, float]:
    array = np.asarray(values, dtype=float)
    return {
        "p50": round(float(np.percentile(array, 50)), 4),
        "p99": round(float(np.percentile(array, 99)), 4),
    }


def _medians(runs: list[dict[str, float]]) -> dict[str, float]:
    return {key: round(statistics.median(run[key] for run in runs), 4) for key in runs[0]}


class _NoAudit:
    def record(self, *args: Any, **kwargs: Any) -> None:
        return None


class _FixedIdentity:
    """ASGI middleware standing for the door: everyone is the bench's admin."""

    def __init__(self, app: Any, identity: Any) -> None:
        self.app = app
        self.identity = identity

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] in ("http", "websocket"):
            scope.setdefault("state", {})["identity"] = self.identity
        await self.app(scope, receive, send)


def _serve(app: Any) -> tuple[Any, int]:
    import uvicorn

    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=0, log_level="warning"))
    threading.Thread(target=server.run, daemon=True).start()
    while not server.started:
        time.sleep(0.02)
    return server, int(server.servers[0].sockets[0].getsockname()[1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--requests", type=int, default=200)
    args = parser.parse_args()

    from starlette.middleware import Middleware

    from app.access.roles import Identity
    from app.api.main import create_app
    from app.settings import load_settings
    from app.station import Station

    data = Path(tempfile.mkdtemp(prefix="emma-bench-auth-"))
    station = Station(load_settings(data=data, ui=False))
    station.start()
    if not station.wait_ready(600.0):
        raise SystemExit(f"the station did not get ready: {station.controller_health()}")
    station.access.add_user("bench", "admin", None)
    token = station.access.create_token("bench", label="bench/auth.py")
    admin = Identity("bench", "admin", "token", "token-bench")

    guarded = create_app(station, ui=False)
    open_app = create_app(station, ui=False)
    open_app.user_middleware = [Middleware(_FixedIdentity, identity=admin)]
    servers = [_serve(guarded), _serve(open_app)]
    clients = {
        "with": httpx.Client(
            base_url=f"http://127.0.0.1:{servers[0][1]}",
            headers={"Authorization": f"Bearer {token}"},
            timeout=30.0,
        ),
        "without": httpx.Client(base_url=f"http://127.0.0.1:{servers[1][1]}", timeout=30.0),
    }

    # Inside Station.command: its own time minus the command's.
    overhead_us: list[float] = []
    real_command = station.command

    def timed_command(
        actor: Any, source: Any, kind: str, action: Any, params: Any, run: Any
    ) -> Any:
        inner: list[float] = []

        def timed_run() -> Any:
            start = time.perf_counter()
            try:
                return run()
            finally:
                inner.append(time.perf_counter() - start)

        start = time.perf_counter()
        result = real_command(actor, source, kind, action, params, timed_run)
        if recording["on"]:
            overhead_us.append((time.perf_counter() - start - sum(inner)) * 1e6)
        return result

    recording = {"on": False}
    station.command = timed_command  # type: ignore[method-assign]
    real_audit = station.audit
    since = clients["with"].get("/api/v1/state").json()["tick"]
    runs: dict[str, dict[str, list[dict[str, float]]]] = {
        side: {"state_ms": [], "command_ms": []} for side in clients
    }
    try:
        for repeat in range(args.repeats):
            for side in ("with", "without") if repeat % 2 == 0 else ("without", "with"):
                http = clients[side]
                station.audit = real_audit if side == "with" else _NoAudit()  # type: ignore[assignment]
                recording["on"] = side == "with"
                for _ in range(10):
                    http.get("/api/v1/state")
                reads, commands = [], []
                for _ in range(args.requests):
                    start = time.perf_counter()
                    http.get("/api/v1/state").raise_for_status()
                    reads.append((time.perf_counter() - start) * 1e3)
                for i in range(max(20, args.requests // 4)):
                    start = time.perf_counter()
                    http.put("/api/v1/speed", json={"speed_scale": 0.5 + 0.1 * (i % 2)})
                    commands.append((time.perf_counter() - start) * 1e3)
                runs[side]["state_ms"].append(_spread(reads))
                runs[side]["command_ms"].append(_spread(commands))
        station.audit = real_audit
        identify = []
        headers = {"authorization": f"Bearer {token}", "host": "127.0.0.1"}
        for _ in range(2000):
            start = time.perf_counter()
            station.gate.identify(headers)
            identify.append((time.perf_counter() - start) * 1e6)
        timing = (
            clients["with"].get("/api/v1/controller/timing", params={"since_tick": since}).json()
        )
        audit_ok = station.audit.flush(5.0) and station.audit.verify().ok
    finally:
        for server, _ in servers:
            server.should_exit = True
        station.close()
    figures = {
        side: {name: _medians(values) for name, values in measured.items()}
        for side, measured in runs.items()
    }
    added = {
        name: {
            key: round(figures["with"][name][key] - figures["without"][name][key], 4)
            for key in ("p50", "p99")
        }
        for name in ("state_ms", "command_ms")
    }
    overhead = _spread(overhead_us)
    print(
        json.dumps(
            {
                "benchmark": "auth",
                "machine": {
                    "cpus": os.cpu_count(),
                    "python": platform.python_version(),
                    "load_1min": round(os.getloadavg()[0], 2),
                },
                "repeats": args.repeats,
                "requests": args.requests,
                "with_access": figures["with"],
                "without_access": figures["without"],
                "added_ms": added,
                "command_overhead_us": overhead,
                "identify_us": _spread(identify),
                "tick_period_ms": timing["period_ms"],
                "late_ticks": timing["late_ticks"],
                "missed_ticks": timing["missed_ticks"],
                "audit_records_verified": audit_ok,
                "goal_added_per_command_p99_ms": 1.0,
                "meets_goal": overhead["p99"] / 1000.0 < 1.0 and added["state_ms"]["p99"] < 1.0,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
