"""REST latency and controller tick time while the controller runs and a training job trains.

Prints one JSON object. The station runs here as `emma serve` runs it (controller process at
50 Hz, uvicorn, the job runner with its worker process), with the arm moving in teleop; a
separate client process sends sequential requests over keep-alive HTTP and reports each
latency. Three phases, each repeated `--repeats` times:

- idle: no requests, no job: the controller's tick time alone;
- without_job: requests, no job;
- job_only: no requests while a training job (the default 638-node grid; another one
  starts when it finishes) trains: the job's own effect on the tick (the goal);
- with_job: requests while the job trains.

Each figure is the median over the repeats with min and max beside it; `ratios` divide the
with-job medians by the without-job ones, which is what stays comparable on a shared
machine. The goal of the issue: the job does not push the tick p99 past 2 ms.

    python bench/api.py [--repeats 3] [--requests 200]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

TICK_P99_GOAL_MS = 2.0


def _percentiles(values_ms: list[float]) -> dict[str, float]:
    array = np.asarray(values_ms, dtype=float)
    return {
        "p50": round(float(np.percentile(array, 50)), 3),
        "p99": round(float(np.percentile(array, 99)), 3),
    }


def _over_repeats(runs: list[dict[str, float]]) -> dict[str, dict[str, float]]:
    """{"p50": {median, min, max}, "p99": {...}} over the repeats."""
    out = {}
    for key in ("p50", "p99"):
        values = [run[key] for run in runs]
        out[key] = {
            "median": round(statistics.median(values), 3),
            "min": round(min(values), 3),
            "max": round(max(values), 3),
        }
    return out


# ---------------------------------------------------------------------- the client process


def client(url: str, requests: int) -> None:
    """Sequential requests; prints {"get_state": [ms...], "ik_1": [...], "ik_1000": [...]}."""
    import httpx

    rng = np.random.default_rng(0)
    points = np.stack(
        [rng.uniform(18.0, 33.0, 1000), np.zeros(1000), rng.uniform(4.0, 25.0, 1000)], axis=-1
    )
    one = {"points_ft": points[:1].tolist()}
    thousand = {"points_ft": points.tolist()}
    out: dict[str, list[float]] = {"get_state": [], "ik_1": [], "ik_1000": []}
    with httpx.Client(base_url=url, timeout=30.0) as http:
        for _ in range(5):  # warm up the connection and the routes
            http.get("/api/v1/state")
            http.post("/api/v1/ik", json=one)
        http.post("/api/v1/ik", json=thousand)
        calls = (
            ("get_state", lambda: http.get("/api/v1/state"), requests),
            ("ik_1", lambda: http.post("/api/v1/ik", json=one), requests),
            ("ik_1000", lambda: http.post("/api/v1/ik", json=thousand), max(10, requests // 10)),
        )
        for name, call, count in calls:
            for _ in range(count):
                start = time.perf_counter()
                response = call()
                out[name].append((time.perf_counter() - start) * 1000.0)
                response.raise_for_status()
    print(json.dumps(out))


# ---------------------------------------------------------------------- the station side


class TickRecorder:
    """Every published tick's computing time (ms), from a controller subscription."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._last = -1
        self._ms: list[float] = []
        self.recording = False

    def __call__(self, state: Any) -> None:
        with self._lock:
            if self.recording and state.tick != self._last:
                self._ms.append(state.tick_duration_s * 1000.0)
            self._last = state.tick

    def start(self) -> None:
        with self._lock:
            self._ms = []
            self.recording = True

    def stop(self) -> list[float]:
        with self._lock:
            self.recording = False
            return list(self._ms)


def run_client(url: str, requests: int) -> dict[str, list[float]]:
    done = subprocess.run(
        [sys.executable, __file__, "--client", url, "--requests", str(requests)],
        capture_output=True,
        text=True,
        check=True,
    )
    result: dict[str, list[float]] = json.loads(done.stdout)
    return result


def measure(url: str, ticks: TickRecorder, requests: int) -> dict[str, dict[str, float]]:
    ticks.start()
    latencies = run_client(url, requests)
    tick_ms = ticks.stop()
    return {
        "get_state_ms": _percentiles(latencies["get_state"]),
        "ik_1_ms": _percentiles(latencies["ik_1"]),
        "ik_1000_ms": _percentiles(latencies["ik_1000"]),
        "tick_ms": _percentiles(tick_ms),
    }


def keep_moving(station: Any, stop: threading.Event) -> None:
    """Teleop: stage 1 swings between 10 and 30 deg, so every tick limits real motion."""
    station.set_mode("teleop")
    high = True
    while not stop.is_set():
        station.set_joint_targets_deg({"stage1_pitch": 30.0 if high else 10.0})
        high = not high
        stop.wait(3.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--requests", type=int, default=200)
    parser.add_argument("--client", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.client:
        client(args.client, args.requests)
        return

    import httpx
    import uvicorn

    from app.api.main import create_app
    from app.settings import load_settings
    from app.station import Station

    data = Path(tempfile.mkdtemp(prefix="emma-bench-api-"))
    settings = load_settings(data=data, port=0, ui=False)
    station = Station(settings)
    station.start()
    if not station.wait_ready(600.0):
        raise SystemExit(f"the station did not get ready: {station.controller_health()}")
    ticks = TickRecorder()
    unsubscribe = station.controller.subscribe(ticks)
    stop_moving = threading.Event()
    mover = threading.Thread(target=keep_moving, args=(station, stop_moving), daemon=True)
    mover.start()

    config = uvicorn.Config(create_app(station), host="127.0.0.1", port=0, log_level="warning")
    server = uvicorn.Server(config)
    serving = threading.Thread(target=server.run, daemon=True)
    serving.start()
    while not server.started:
        time.sleep(0.05)
    port = server.servers[0].sockets[0].getsockname()[1]
    url = f"http://127.0.0.1:{port}"

    idle: list[dict[str, float]] = []
    job_idle: list[dict[str, float]] = []
    without: list[dict[str, dict[str, float]]] = []
    with_job: list[dict[str, dict[str, float]]] = []
    job_ok = True
    try:
        for _ in range(args.repeats):
            ticks.start()
            time.sleep(3.0)
            idle.append(_percentiles(ticks.stop()))
            without.append(measure(url, ticks, args.requests))
        jobs_started = 0

        def running_job(http: httpx.Client, job: dict[str, Any] | None) -> dict[str, Any]:
            """The job being trained; a new one (the default grid) when the last finished."""
            nonlocal jobs_started
            if job is not None and http.get(job["links"]["self"]).json()["status"] == "running":
                return job
            jobs_started += 1
            spec = {"name": f"bench-{os.getpid()}-{jobs_started}", "grid": {"kind": "plane"}}
            job = dict(http.post("/api/v1/training-jobs", json=spec).json())
            # Measure only once the worker trains (past its start-up and imports).
            deadline = time.monotonic() + 120.0
            while http.get(job["links"]["self"]).json()["progress"] is None:
                if time.monotonic() > deadline:
                    raise SystemExit("bench/api.py: the training job did not start")
                time.sleep(0.2)
            return job

        with httpx.Client(base_url=url, timeout=30.0) as http:
            job: dict[str, Any] | None = None
            for _ in range(args.repeats):
                job = running_job(http, job)
                ticks.start()
                time.sleep(3.0)
                job_idle.append(_percentiles(ticks.stop()))
                job = running_job(http, job)
                with_job.append(measure(url, ticks, args.requests))
                job_ok &= http.get(job["links"]["self"]).json()["status"] == "running"
            if job is not None:
                http.post(job["links"]["cancel"])
    finally:
        stop_moving.set()
        unsubscribe()
        server.should_exit = True
        serving.join(10.0)
        station.close()

    def phase(runs: list[dict[str, dict[str, float]]]) -> dict[str, Any]:
        return {key: _over_repeats([run[key] for run in runs]) for key in runs[0]}

    without_summary, with_summary = phase(without), phase(with_job)
    ratios = {
        f"{key}_{p}": round(with_summary[key][p]["median"] / without_summary[key][p]["median"], 2)
        for key in with_summary
        for p in ("p50", "p99")
    }
    # The job's own effect: ticks while it trains and no request arrives.
    tick_p99 = _over_repeats(job_idle)["p99"]["median"]
    print(
        json.dumps(
            {
                "benchmark": "api",
                "command": "python bench/api.py"
                + ("" if args.repeats == 3 else f" --repeats {args.repeats}")
                + ("" if args.requests == 200 else f" --requests {args.requests}"),
                "machine": {
                    "python": platform.python_version(),
                    "cpus": os.cpu_count(),
                    "load_average_1min": round(os.getloadavg()[0], 2),
                },
                "controller_rate_hz": settings.rate_hz,
                "repeats": args.repeats,
                "requests_per_repeat": {
                    "get_state": args.requests,
                    "ik_1": args.requests,
                    "ik_1000": max(10, args.requests // 10),
                },
                "idle": {"tick_ms": _over_repeats(idle)},
                "job_only": {"tick_ms": _over_repeats(job_idle)},
                "without_job": without_summary,
                "with_job": with_summary,
                "ratios_with_over_without_job": ratios,
                "job_running_throughout": job_ok,
                "jobs_started": jobs_started,
                "goal": {
                    "tick_p99_ms_at_most": TICK_P99_GOAL_MS,
                    "tick_p99_ms_job_only": tick_p99,
                    "tick_p99_ms_with_job_and_requests": with_summary["tick_ms"]["p99"]["median"],
                    "met": tick_p99 <= TICK_P99_GOAL_MS,
                },
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
