"""E-stop latency and tick period under load, the controller in its own process.

Prints one JSON object. `emma serve` runs as a user runs it (a subprocess: web tier,
controller process, job runner; no UI), and load generators run in processes of their own.
For each scenario the arm is set moving again and again and stopped with
`POST /api/v1/estop` at a random moment; each stop gives

- to_controller_ms: request sent -> the datagram's arrival in the controller process
  (stamped there by the e-stop listener, on the same monotonic clock as the sender's);
- to_tick_ms: request sent -> the first decelerating tick (the tick that latched the
  e-stop: to_controller plus the wait for the next tick slot, 0 to 20 ms at 50 Hz);
- answer_ms: request sent -> the HTTP answer (the first state that shows the stop);

and over the whole scenario the tick periods and computing times, from
`/api/v1/controller/timing` (every tick, not a sample). Scenarios:

- idle: nothing else;
- cold_start: a first start with an empty numba cache (kernels compiled from nothing):
  the time to ready, the first robotic target's answer against the next ones', then stops;
- ik_flood: 4 clients sending 10 000-point `/ik` batches back to back;
- state_pollers: 50 clients polling `/state` at once;
- training_job: a training job (the default 638-node grid) running;
- replan: a new robotic target every tick (50 Hz) while the arm follows;
- all: every load at once (robotic with the re-plans);
- world_plans: the example world, the arm moving to far targets while two clients ask for
  previews across the tank's contents back to back, beside a CPU-bound program;
- sweep_start: the example world, each stop of the arm on the docs' sweep just started
  (its planning: an approach round the contents, the gripper-down raster), beside a
  CPU-bound program.

Goals (issue 11): to_tick p99 <= 20 ms and max <= 40 ms in every case; answer p99 <= 50 ms;
tick period p99 <= 22 ms and no missed tick; the first target on a cold start answered in
<= 50 ms; the tick's own cost p99 < 2 ms in robotic mode with a moving target. And (issue
32) no stop for a silent station (link lost) and no controller loss in any scenario.

    python bench/stop.py [--stops 20] [--scenarios idle,ik_flood,...]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import os
import platform
import shutil
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import httpx
import numpy as np
from _serve import REPO, Neighbour, bearer, replan, spread
from _serve import Loads as _Loads
from _serve import Serve as _Serve

SCENARIOS = (
    "idle",
    "cold_start",
    "ik_flood",
    "state_pollers",
    "training_job",
    "replan",
    "all",
    "world_plans",
    "sweep_start",
)
WORLD = ("world_plans", "sweep_start")
"""Scenarios in the example world (`--world worlds/example-tank.toml`), each beside a
CPU-bound program: planning round its contents is the heaviest work the station does."""
WORLD_ARGS = ("--world", str(REPO / "worlds" / "example-tank.toml"), "--table", "example-tank")
SWEEP = {
    "region": {"x_min_ft": 22, "x_max_ft": 30, "y_min_ft": -6, "y_max_ft": 6},
    "spacing_ft": 1.0,
    "standoff_ft": 2.5,
}
"""The docs' sweep (docs/rest.md)."""
GOALS = {
    "to_tick_p99_ms": 20.0,
    "to_tick_max_ms": 40.0,
    "answer_p99_ms": 50.0,
    "tick_period_p99_ms": 22.0,
    "missed_ticks": 0,
    "first_target_ms": 50.0,
    "tick_duration_p99_ms": 2.0,
}


class Serve(_Serve):
    """`emma serve --no-ui` as a subprocess on a free port, with its own data folder."""

    def __init__(self, *, cache_dir: Path | None = None, args: tuple[str, ...] = ()) -> None:
        super().__init__(ui=False, cache_dir=cache_dir, args=args)


# ---------------------------------------------------------------------- load generators


def _ik_flood(url: str, token: str, stop: Any, counter: Any) -> None:
    rng = np.random.default_rng(os.getpid())
    r, phi = rng.uniform(15.0, 36.0, 10_000), rng.uniform(-math.pi, math.pi, 10_000)
    points = np.stack([r * np.cos(phi), r * np.sin(phi), rng.uniform(1.0, 29.0, 10_000)], -1)
    body = json.dumps({"points_ft": points.round(3).tolist()}).encode()
    headers = {"content-type": "application/json"}
    with httpx.Client(base_url=url, timeout=60.0, headers=bearer(token)) as http:
        while not stop.is_set():
            http.post("/api/v1/ik", content=body, headers=headers)
            with counter.get_lock():
                counter.value += 1


def _pollers(url: str, token: str, stop: Any, counter: Any, clients: int = 50) -> None:
    async def poll(http: httpx.AsyncClient) -> None:
        while not stop.is_set():
            await http.get("/api/v1/state")
            with counter.get_lock():
                counter.value += 1

    async def run() -> None:
        limits = httpx.Limits(max_connections=clients, max_keepalive_connections=clients)
        async with httpx.AsyncClient(
            base_url=url, timeout=60.0, limits=limits, headers=bearer(token)
        ) as http:
            await asyncio.gather(*(poll(http) for _ in range(clients)))

    asyncio.run(run())


def _training(url: str, token: str, stop: Any, counter: Any) -> None:
    """Keep one training job of the default grid running."""
    with httpx.Client(base_url=url, timeout=60.0, headers=bearer(token)) as http:
        job: dict[str, Any] | None = None
        while not stop.is_set():
            if job is None or http.get(job["links"]["self"]).json()["status"] not in (
                "queued",
                "running",
            ):
                spec = {"name": f"bench-{os.getpid()}-{counter.value}", "grid": {"kind": "plane"}}
                job = dict(http.post("/api/v1/training-jobs", json=spec).json())
                with counter.get_lock():
                    counter.value += 1
            stop.wait(0.5)
        if job is not None:
            http.post(job["links"]["cancel"])


def _world_plans(url: str, token: str, stop: Any, counter: Any) -> None:
    """Previews across the example world's contents, back to back (the issue's /plan that
    held the web tier long enough to silence its heartbeat)."""
    with httpx.Client(base_url=url, timeout=120.0, headers=bearer(token)) as http:
        while not stop.is_set():
            http.post("/api/v1/plan", json={"x_ft": -13.0, "y_ft": 0.0, "z_ft": 10.0})
            with counter.get_lock():
                counter.value += 1


LOADS: dict[str, list[tuple[str, Callable[..., None]]]] = {
    "world_plans": [("plans", _world_plans)] * 2,
    "sweep_start": [],
    "idle": [],
    "cold_start": [],
    "ik_flood": [("ik_flood", _ik_flood)] * 4,
    "state_pollers": [("state_pollers", _pollers)],
    "training_job": [("training_job", _training)],
    "replan": [("replan", replan)],
    "all": [
        *[("ik_flood", _ik_flood)] * 4,
        ("state_pollers", _pollers),
        ("training_job", _training),
        ("replan", replan),
    ],
}


class Loads(_Loads):
    """The load generators of a scenario, each in its own process (nice 10)."""

    def __init__(self, url: str, token: str, loads: list[tuple[str, Callable[..., None]]]) -> None:
        super().__init__([(name, target, (url, token)) for name, target in loads])


# ---------------------------------------------------------------------- the stops


def _until(serve: Serve, predicate: Callable[[dict[str, Any]], bool], timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate(serve.state()):
            return True
        time.sleep(0.05)
    return False


def _move(serve: Serve, robotic: bool | str, sign: float) -> None:
    """Reset the latched stop (at rest) and set the arm moving: teleop (False), following
    the re-planner's targets (True), to a far target in the world ("target") or along the
    docs' sweep ("sweep")."""
    http = serve.http
    _until(serve, lambda s: s["at_rest"], 60.0)
    http.post("/api/v1/reset").raise_for_status()
    if robotic in ("target", "sweep"):
        http.put("/api/v1/mode", json={"mode": "robotic"}).raise_for_status()
        if robotic == "sweep":
            started = http.post("/api/v1/tasks/sweep/start", json=SWEEP, timeout=120.0)
            if started.status_code == 422:
                # Stopped where no sweep starts from (low over the waste, by a pipe): back
                # to the sweep's own start, then again.
                print(f"bench/stop.py: sweep refused ({started.json()['detail']}); retrying",
                      file=sys.stderr)  # fmt: skip
                _home(serve)
                started = http.post("/api/v1/tasks/sweep/start", json=SWEEP, timeout=120.0)
            started.raise_for_status()
        else:
            far = {"x_ft": 30.0 if sign > 0 else 24.0, "y_ft": 0.0, "z_ft": 10.0}
            moved = http.put("/api/v1/target", json=far, timeout=120.0)
            if moved.status_code == 422:
                # Stopped where no path round the contents leads there: home, then again.
                print(f"bench/stop.py: target refused ({moved.json()['detail']}); retrying",
                      file=sys.stderr)  # fmt: skip
                _home(serve)
                moved = http.put("/api/v1/target", json=far, timeout=120.0)
            moved.raise_for_status()
        _until(serve, lambda s: not s["at_rest"], 10.0)
        return
    if robotic:
        http.put("/api/v1/mode", json={"mode": "robotic"}).raise_for_status()
        # The re-planner sends the targets; wait until the arm follows one.
        _until(serve, lambda s: s["path_length_ft"] is not None and not s["at_rest"], 10.0)
        return
    http.put("/api/v1/mode", json={"mode": "teleop"}).raise_for_status()
    response = http.put("/api/v1/joints", json={"angles_deg": {"mast_roll": 90.0 * sign}})
    response.raise_for_status()


def _home(serve: Serve) -> None:
    """The TCP to the sweep's own start, clear of the contents, and at rest there."""
    home = {"x_ft": 25.0, "y_ft": 0.0, "z_ft": 14.0}
    serve.http.put("/api/v1/target", json=home, timeout=120.0).raise_for_status()
    _until(serve, lambda s: s["at_rest"] and s["path_length_ft"] is None, 120.0)


def stops(serve: Serve, count: int, *, robotic: bool | str, seed: int) -> dict[str, Any]:
    """`count` e-stops of a moving arm at random moments; latencies and tick timing."""
    rng = np.random.default_rng(seed)
    since = serve.state()["tick"]
    to_controller, to_tick, answer, not_shown = [], [], [], 0
    for i in range(count):
        _move(serve, robotic, 1.0 if i % 2 == 0 else -1.0)
        time.sleep(float(rng.uniform(0.3, 0.7)))
        sent = time.monotonic()
        response = serve.http.post("/api/v1/estop")
        answered = time.monotonic()
        body = response.json()
        answer.append((answered - sent) * 1e3)
        if body["estop"]:
            to_tick.append((body["time_s"] - sent) * 1e3)
            to_controller.append((body["estop_received_s"] - sent) * 1e3)
        else:
            not_shown += 1  # the answer came before the latching state: counted apart
    timing = serve.http.get(
        "/api/v1/controller/timing", params={"since_tick": since, "samples": True}
    ).json()
    log = serve.log_tail()
    return {
        "link_lost_stops": log.count("link lost"),
        "controller_losses": log.count("controller lost"),
        "to_controller_ms": spread(to_controller),
        "to_tick_ms": spread(to_tick),
        "answer_ms": spread(answer),
        "answers_without_the_stop": not_shown,
        "tick_period_ms": spread(timing["periods_ms"]),
        "tick_duration_ms": spread(timing["durations_ms"]),
        "late_ticks": timing["late_ticks"],
        "missed_ticks": timing["missed_ticks"],
        "ticks": timing["ticks"],
    }


def first_targets(serve: Serve, count: int = 20) -> dict[str, Any]:
    """The first robotic target's answer time against the next ones' (ms)."""
    http = serve.http
    http.put("/api/v1/mode", json={"mode": "robotic"}).raise_for_status()
    tcp = serve.state()["tcp_ft"]
    times = []
    for i in range(count + 1):
        target = {"x_ft": tcp["x_ft"] + 0.2 + 0.01 * i, "y_ft": tcp["y_ft"], "z_ft": tcp["z_ft"]}
        sent = time.monotonic()
        http.put("/api/v1/target", json=target).raise_for_status()
        times.append((time.monotonic() - sent) * 1e3)
    http.put("/api/v1/mode", json={"mode": "stopped"}).raise_for_status()
    http.post("/api/v1/estop")
    return {"first_ms": round(times[0], 3), "next_ms": spread(times[1:])}


def _goals(result: dict[str, Any]) -> dict[str, bool]:
    met = {
        "to_tick_p99": (result["to_tick_ms"]["p99"] or 0) <= GOALS["to_tick_p99_ms"],
        "to_tick_max": (result["to_tick_ms"]["max"] or 0) <= GOALS["to_tick_max_ms"],
        "answer_p99": (result["answer_ms"]["p99"] or 0) <= GOALS["answer_p99_ms"],
        "tick_period_p99": (result["tick_period_ms"]["p99"] or 0) <= GOALS["tick_period_p99_ms"],
        "no_missed_tick": result["missed_ticks"] == GOALS["missed_ticks"],
        "no_link_lost_stop": result["link_lost_stops"] == 0,
        "no_controller_loss": result["controller_losses"] == 0,
    }
    if "first_target" in result:
        met["first_target"] = result["first_target"]["first_ms"] <= GOALS["first_target_ms"]
    return met


def run_scenario(name: str, count: int, seed: int) -> dict[str, Any]:
    cache = Path(tempfile.mkdtemp(prefix="emma-bench-numba-")) if name == "cold_start" else None
    serve = Serve(cache_dir=cache, args=WORLD_ARGS if name in WORLD else ())
    try:
        result: dict[str, Any] = {"ready_s": round(serve.wait_ready(), 2)}
        token = serve.sign_in()
        if name == "cold_start":
            result["first_target"] = first_targets(serve)
        robotic: bool | str = name in ("replan", "all")
        if name in WORLD:
            robotic = "sweep" if name == "sweep_start" else "target"
        with Neighbour(1 if name in WORLD else 0):
            loads = Loads(serve.url, token, LOADS[name])
            time.sleep(2.0)  # the loads under way
            try:
                result.update(stops(serve, count, robotic=robotic, seed=seed))
            finally:
                result["load_per_s"] = loads.close()
        result["neighbour"] = name in WORLD
        result["goals_met"] = _goals(result)
        return result
    finally:
        serve.close()
        if cache is not None:
            shutil.rmtree(cache, ignore_errors=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--stops", type=int, default=20, help="e-stops per scenario")
    parser.add_argument("--scenarios", default=",".join(SCENARIOS))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    names = [n for n in args.scenarios.split(",") if n]
    unknown = sorted(set(names) - set(SCENARIOS))
    if unknown:
        raise SystemExit(f"unknown scenarios {unknown}; choose from {', '.join(SCENARIOS)}")
    results = {name: run_scenario(name, args.stops, args.seed) for name in names}
    print(
        json.dumps(
            {
                "benchmark": "stop",
                "machine": {
                    "cpus": os.cpu_count(),
                    "python": platform.python_version(),
                    "load_1min": round(os.getloadavg()[0], 2),
                },
                "stops_per_scenario": args.stops,
                "goals": GOALS,
                "scenarios": results,
                "all_goals_met": all(all(r["goals_met"].values()) for r in results.values()),
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    threading.current_thread().name = "bench-stop"
    main()
