"""REST latency, the state feed and stream, and the controller's tick, in one run.

Prints one JSON object. The station runs here as `emma serve` runs it (controller process at
50 Hz, uvicorn, the job runner with its worker process), with the arm moving in teleop and a
bearer token on every request. Clients run in separate processes.

Requests (`--repeats` times each):

- idle: no requests, no job: the controller's tick time alone;
- without_job: sequential requests (`/state`, `/ik` of 1 and 1 000 points), no job;
- job_only: no requests while a training job (the default 638-node grid; another one
  starts when it finishes) trains: the job's own effect on the tick;
- with_job: the requests while the job trains.

`GET /state` under load (issue 14), before and after in the same run: 1, 10 and 50
concurrent clients (keep-alive connections from one client process, a minimal HTTP/1.1
client so that the client's own cost stays small), each polling at `--poll-hz` (10 Hz,
random phases), for `--seconds`; latency from the moment a request was due (so a server
that falls behind is charged for it). `per_request` is the route as it was before the shared
feed (the state converted and serialised through the response model for each request,
mounted by the bench beside the real one); `shared` is `GET /state` now (the station's
`StateFeed`: one serialisation per tick for every reader). The two alternate within each
repeat. `50_back_to_back` is 50 clients polling with no pause: the throughput.

`GET /state/stream` (server-sent events at the tick rate, 50 Hz): 1, 10 and 50 subscribers;
events a second per subscriber, ticks missed, and the delay from the tick's start
(`time_s`, the controller's monotonic clock) to the client having the event parsed.

The tick's p99 is recorded under each load. Each figure is the median over the repeats
with min and max beside it.

    python bench/api.py [--repeats 3] [--requests 200] [--seconds 5] [--only state]
"""

from __future__ import annotations

import argparse
import asyncio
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
STATE_P99_GOAL_MS = 20.0
"""Issue 14: 50 concurrent `GET /state` clients see p99 at most this."""
CLIENTS = (1, 10, 50)
SATURATED_CLIENTS = 50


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


# ---------------------------------------------------------------------- the client processes


def client(url: str, token: str, requests: int) -> None:
    """Sequential requests; prints {"get_state": [ms...], "ik_1": [...], "ik_1000": [...]}."""
    import httpx

    rng = np.random.default_rng(0)
    points = np.stack(
        [rng.uniform(18.0, 33.0, 1000), np.zeros(1000), rng.uniform(4.0, 25.0, 1000)], axis=-1
    )
    one = {"points_ft": points[:1].tolist()}
    thousand = {"points_ft": points.tolist()}
    out: dict[str, list[float]] = {"get_state": [], "ik_1": [], "ik_1000": []}
    headers = {"Authorization": f"Bearer {token}"}
    with httpx.Client(base_url=url, timeout=30.0, headers=headers) as http:
        for _ in range(5):  # warm up the connection and the routes
            http.get("/api/v1/state").raise_for_status()
            http.post("/api/v1/ik", json=one).raise_for_status()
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


async def _read_response(reader: asyncio.StreamReader) -> tuple[int, bytes]:
    """(status, body) of one HTTP/1.1 answer framed by Content-Length."""
    head = await reader.readuntil(b"\r\n\r\n")
    lines = head.decode("latin-1").split("\r\n")
    status = int(lines[0].split(" ", 2)[1])
    length = 0
    for line in lines[1:]:
        name, _, value = line.partition(":")
        if name.strip().lower() == "content-length":
            length = int(value)
    return status, await reader.readexactly(length)


async def _poll_state(
    host: str, port: int, token: str, clients: int, seconds: float, poll_hz: float, path: str
) -> dict[str, Any]:
    """`clients` keep-alive connections polling GET `path` at `poll_hz` each (0: back to
    back) for `seconds`; latencies (ms) from when each request was due."""
    request = (
        f"GET {path} HTTP/1.1\r\nHost: {host}:{port}\r\nAuthorization: Bearer {token}\r\n\r\n"
    ).encode()
    loop = asyncio.get_running_loop()
    latencies: list[float] = []
    errors = 0
    rng = np.random.default_rng(clients)

    async def one(phase: float) -> None:
        nonlocal errors
        reader, writer = await asyncio.open_connection(host, port)
        writer.write(request)  # warm the connection up, not recorded
        await _read_response(reader)
        end = loop.time() + seconds
        period = 1.0 / poll_hz if poll_hz > 0 else 0.0
        due = loop.time() + phase * period
        while due < end:
            await asyncio.sleep(max(0.0, due - loop.time()))
            writer.write(request)
            status, body = await _read_response(reader)
            done = loop.time()
            if status != 200 or not body.startswith(b"{"):
                errors += 1
            latencies.append((done - due) * 1000.0)
            due = due + period if period else done
        writer.close()

    start = loop.time()
    await asyncio.gather(*(one(float(rng.uniform())) for _ in range(clients)))
    elapsed = loop.time() - start
    return {"latencies_ms": latencies, "errors": errors, "elapsed_s": elapsed}


async def _subscribe(
    host: str, port: int, token: str, clients: int, seconds: float, rate_hz: float, path: str
) -> dict[str, Any]:
    """`clients` subscribers of GET /state/stream for `seconds`: per subscriber its events
    a second and ticks missed; every event's delay (ms) from its tick's start."""
    request = (
        f"GET {path}?rate_hz={rate_hz} HTTP/1.1\r\nHost: {host}:{port}\r\n"
        f"Authorization: Bearer {token}\r\nAccept: text/event-stream\r\n\r\n"
    ).encode()
    loop = asyncio.get_running_loop()
    delays: list[float] = []
    rates: list[float] = []
    missed: list[int] = []

    async def one() -> None:
        reader, writer = await asyncio.open_connection(host, port)
        writer.write(request)
        head = (await reader.readuntil(b"\r\n\r\n")).decode("latin-1")
        if " 200 " not in head.split("\r\n", 1)[0] or "chunked" not in head.lower():
            raise SystemExit(f"bench/api.py: the stream answered {head!r}")
        buffer = b""
        first: float | None = None
        events = 0
        gaps = 0
        last_tick: int | None = None
        end = loop.time() + seconds
        while loop.time() < end:
            size = int((await reader.readuntil(b"\r\n")).strip(), 16)
            if size == 0:
                break
            buffer += (await reader.readexactly(size + 2))[:-2]
            buffer = buffer.replace(b"\r\n", b"\n")
            while b"\n\n" in buffer:
                event, buffer = buffer.split(b"\n\n", 1)
                data = [
                    line[5:].strip() for line in event.split(b"\n") if line.startswith(b"data:")
                ]
                if not data:
                    continue  # a comment (keep-alive ping)
                state = json.loads(b"\n".join(data))
                now = time.monotonic()
                delays.append((now - state["time_s"]) * 1000.0)
                if last_tick is not None:
                    gaps += max(0, state["tick"] - last_tick - 1)
                last_tick = state["tick"]
                if first is None:
                    first = now
                else:
                    events += 1
        writer.close()
        if first is not None:
            rates.append(events / max(1e-9, time.monotonic() - first))
        missed.append(gaps)

    await asyncio.gather(*(one() for _ in range(clients)))
    return {"delays_ms": delays, "events_per_s": rates, "ticks_missed": missed}


def load_client(
    kind: str, url: str, token: str, clients: int, seconds: float, hz: float, path: str
) -> None:
    """Prints the JSON of one `_poll_state` ("poll") or `_subscribe` ("stream") run."""
    host, port = url.removeprefix("http://").rsplit(":", 1)
    run = _poll_state if kind == "poll" else _subscribe
    print(json.dumps(asyncio.run(run(host, int(port), token, clients, seconds, hz, path))))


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


def _subprocess(*args: str) -> Any:
    done = subprocess.run(
        [sys.executable, __file__, *args], capture_output=True, text=True, check=False
    )
    if done.returncode != 0:
        raise SystemExit(f"bench/api.py: a client failed:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout)


def measure(url: str, token: str, ticks: TickRecorder, requests: int) -> dict[str, Any]:
    ticks.start()
    latencies = _subprocess("--client", url, "--token", token, "--requests", str(requests))
    tick_ms = ticks.stop()
    return {
        "get_state_ms": _percentiles(latencies["get_state"]),
        "ik_1_ms": _percentiles(latencies["ik_1"]),
        "ik_1000_ms": _percentiles(latencies["ik_1000"]),
        "tick_ms": _percentiles(tick_ms),
    }


def load(
    kind: str,
    url: str,
    path: str,
    token: str,
    ticks: TickRecorder,
    clients: int,
    seconds: float,
    hz: float,
) -> dict[str, Any]:
    """One poll or stream run of `clients` clients on `path`, with the ticks it overlapped."""
    ticks.start()
    found = _subprocess(
        "--load", kind, url, "--path", path, "--token", token, "--clients", str(clients),
        "--seconds", str(seconds), "--hz", str(hz),
    )  # fmt: skip
    found["tick_ms"] = _percentiles(ticks.stop())
    return dict(found)


def keep_moving(station: Any, stop: threading.Event) -> None:
    """Teleop: stage 1 swings between 10 and 30 deg, so every tick limits real motion."""
    station.set_mode("teleop")
    high = True
    while not stop.is_set():
        station.set_joint_targets_deg({"stage1_pitch": 30.0 if high else 10.0})
        high = not high
        stop.wait(3.0)


PER_REQUEST_PATH = "/api/v1/bench/state-per-request"


def add_per_request_route(app: Any) -> None:
    """`GET /state` as the station answered it before the shared feed (issue 14), at
    PER_REQUEST_PATH: the state converted and serialised through the response model for
    every request, behind the same door and role check."""
    from app.api.convert import state_out
    from app.api.deps import StationDep, Watch
    from app.api.schemas.responses import StateOut

    async def get_state_per_request(station: StationDep) -> StateOut:
        return state_out(station)

    # This file's annotations are strings; the names they need are local to this function.
    get_state_per_request.__annotations__ = {"station": StationDep, "return": StateOut}

    app.add_api_route(PER_REQUEST_PATH, get_state_per_request, dependencies=[Watch])


def requests_phases(
    url: str, token: str, ticks: TickRecorder, repeats: int, requests: int
) -> dict[str, Any]:
    import httpx

    idle: list[dict[str, float]] = []
    job_idle: list[dict[str, float]] = []
    without: list[dict[str, dict[str, float]]] = []
    with_job: list[dict[str, dict[str, float]]] = []
    job_ok = True
    for _ in range(repeats):
        ticks.start()
        time.sleep(3.0)
        idle.append(_percentiles(ticks.stop()))
        without.append(measure(url, token, ticks, requests))
    jobs_started = 0

    def running_job(http: httpx.Client, job: dict[str, Any] | None) -> dict[str, Any]:
        """The job being trained; a new one (the default grid) when the last finished."""
        nonlocal jobs_started
        if job is not None and http.get(job["links"]["self"]).json()["status"] == "running":
            return job
        jobs_started += 1
        spec = {"name": f"bench-{os.getpid()}-{jobs_started}", "grid": {"kind": "plane"}}
        answer = http.post("/api/v1/training-jobs", json=spec)
        answer.raise_for_status()
        job = dict(answer.json())
        # Measure only once the worker trains (past its start-up and imports).
        deadline = time.monotonic() + 120.0
        while http.get(job["links"]["self"]).json()["progress"] is None:
            if time.monotonic() > deadline:
                raise SystemExit("bench/api.py: the training job did not start")
            time.sleep(0.2)
        return job

    headers = {"Authorization": f"Bearer {token}"}
    with httpx.Client(base_url=url, timeout=30.0, headers=headers) as http:
        job: dict[str, Any] | None = None
        for _ in range(repeats):
            job = running_job(http, job)
            ticks.start()
            time.sleep(3.0)
            job_idle.append(_percentiles(ticks.stop()))
            job = running_job(http, job)
            with_job.append(measure(url, token, ticks, requests))
            job_ok &= http.get(job["links"]["self"]).json()["status"] == "running"
        if job is not None:
            http.post(job["links"]["cancel"])

    def phase(runs: list[dict[str, dict[str, float]]]) -> dict[str, Any]:
        return {key: _over_repeats([run[key] for run in runs]) for key in runs[0]}

    without_summary, with_summary = phase(without), phase(with_job)
    ratios = {
        f"{key}_{p}": round(with_summary[key][p]["median"] / without_summary[key][p]["median"], 2)
        for key in with_summary
        for p in ("p50", "p99")
    }
    return {
        "requests_per_repeat": {
            "get_state": requests,
            "ik_1": requests,
            "ik_1000": max(10, requests // 10),
        },
        "idle": {"tick_ms": _over_repeats(idle)},
        "job_only": {"tick_ms": _over_repeats(job_idle)},
        "without_job": without_summary,
        "with_job": with_summary,
        "ratios_with_over_without_job": ratios,
        "job_running_throughout": job_ok,
        "jobs_started": jobs_started,
    }


def _median_of(values: list[float]) -> dict[str, float]:
    return {
        "median": round(statistics.median(values), 3),
        "min": round(min(values), 3),
        "max": round(max(values), 3),
    }


def state_phases(
    app: Any, url: str, token: str, ticks: TickRecorder, args: argparse.Namespace
) -> dict[str, Any]:
    """GET /state under 1, 10 and 50 pollers and back-to-back, per-request against shared
    serialisation, alternating within each repeat."""
    feed = app.state.feed
    paths = {"per_request": PER_REQUEST_PATH, "shared": "/api/v1/state"}
    runs: dict[str, dict[str, list[dict[str, Any]]]] = {name: {} for name in paths}
    for repeat in range(args.repeats):
        order = list(paths) if repeat % 2 == 0 else list(reversed(paths))
        # (label, clients, each one's rate; 0 Hz: back to back)
        loads = [(str(n), n, args.poll_hz) for n in CLIENTS]
        loads.append((f"{SATURATED_CLIENTS}_back_to_back", SATURATED_CLIENTS, 0.0))
        for label, clients, hz in loads:
            for name in order:
                builds = feed.builds
                found = load("poll", url, paths[name], token, ticks, clients, args.seconds, hz)
                count = len(found["latencies_ms"])
                run = {
                    **_percentiles(found["latencies_ms"]),
                    "requests_per_s": count / found["elapsed_s"],
                    "errors": found["errors"],
                    "tick_p99_ms": found["tick_ms"]["p99"],
                }
                if name == "shared":
                    run["serialisations_per_request"] = (feed.builds - builds) / max(1, count)
                runs[name].setdefault(label, []).append(run)
    return {
        name: {
            label: {figure: _median_of([run[figure] for run in rs]) for figure in rs[0]}
            for label, rs in by_load.items()
        }
        for name, by_load in runs.items()
    }


def stream_phases(
    url: str, token: str, ticks: TickRecorder, args: argparse.Namespace, rate_hz: float
) -> dict[str, Any]:
    runs: dict[int, list[dict[str, Any]]] = {}
    for _ in range(args.repeats):
        for clients in CLIENTS:
            found = load(
                "stream", url, "/api/v1/state/stream", token, ticks, clients, args.seconds, rate_hz
            )
            delays = _percentiles(found["delays_ms"])
            runs.setdefault(clients, []).append(
                {
                    "events_per_s_per_client": statistics.median(found["events_per_s"]),
                    "lowest_events_per_s": min(found["events_per_s"]),
                    "ticks_missed_per_client": statistics.median(found["ticks_missed"]),
                    "delay_ms_p50": delays["p50"],
                    "delay_ms_p99": delays["p99"],
                    "tick_p99_ms": found["tick_ms"]["p99"],
                }
            )
    return {
        str(clients): {figure: _median_of([run[figure] for run in rs]) for figure in rs[0]}
        for clients, rs in runs.items()
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--requests", type=int, default=200)
    parser.add_argument("--seconds", type=float, default=5.0, help="Each load phase's length.")
    parser.add_argument("--poll-hz", type=float, default=10.0, help="Each poller's rate.")
    parser.add_argument("--only", choices=("requests", "state"), help="One part of the bench.")
    parser.add_argument("--client", help=argparse.SUPPRESS)
    parser.add_argument("--load", nargs=2, help=argparse.SUPPRESS)
    parser.add_argument("--token", help=argparse.SUPPRESS)
    parser.add_argument("--clients", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--hz", type=float, help=argparse.SUPPRESS)
    parser.add_argument("--path", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.client:
        client(args.client, args.token, args.requests)
        return
    if args.load:
        load_client(
            args.load[0], args.load[1], args.token, args.clients, args.seconds, args.hz, args.path
        )
        return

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
    station.access.add_user("bench", "engineer", None)
    token = station.access.create_token("bench", label="bench/api.py")
    ticks = TickRecorder()
    unsubscribe = station.controller.subscribe(ticks)
    stop_moving = threading.Event()
    mover = threading.Thread(target=keep_moving, args=(station, stop_moving), daemon=True)
    mover.start()

    app = create_app(station)
    add_per_request_route(app)
    config = uvicorn.Config(app, host="127.0.0.1", port=0, log_level="warning")
    server = uvicorn.Server(config)
    serving = threading.Thread(target=server.run, daemon=True)
    serving.start()
    while not server.started:
        time.sleep(0.05)
    port = server.servers[0].sockets[0].getsockname()[1]
    url = f"http://127.0.0.1:{port}"

    result: dict[str, Any] = {}
    try:
        if args.only in (None, "state"):
            result["state_polling"] = state_phases(app, url, token, ticks, args)
            result["state_stream"] = stream_phases(url, token, ticks, args, settings.rate_hz)
        if args.only in (None, "requests"):
            result.update(requests_phases(url, token, ticks, args.repeats, args.requests))
    finally:
        stop_moving.set()
        unsubscribe()
        server.should_exit = True
        serving.join(10.0)
        station.close()

    goals: dict[str, Any] = {}
    if "job_only" in result:
        tick_p99 = result["job_only"]["tick_ms"]["p99"]["median"]
        goals["tick_while_training"] = {
            "tick_p99_ms_at_most": TICK_P99_GOAL_MS,
            "tick_p99_ms_job_only": tick_p99,
            "tick_p99_ms_with_job_and_requests": result["with_job"]["tick_ms"]["p99"]["median"],
            "met": tick_p99 <= TICK_P99_GOAL_MS,
        }
    if "state_polling" in result:
        fifty = result["state_polling"]["shared"][str(CLIENTS[-1])]
        worst_tick = max(
            [run["tick_p99_ms"]["median"] for run in result["state_polling"]["shared"].values()]
            + [run["tick_p99_ms"]["median"] for run in result["state_stream"].values()]
        )
        goals["state_under_load"] = {
            "clients": CLIENTS[-1],
            "get_state_p99_ms_at_most": STATE_P99_GOAL_MS,
            "get_state_p99_ms": fifty["p99"]["median"],
            "tick_p99_ms_at_most": TICK_P99_GOAL_MS,
            "worst_tick_p99_ms_under_load": worst_tick,
            "met": fifty["p99"]["median"] <= STATE_P99_GOAL_MS and worst_tick <= TICK_P99_GOAL_MS,
        }
    command = "python bench/api.py"
    for flag, default in (("repeats", 3), ("requests", 200), ("seconds", 5.0), ("poll_hz", 10.0)):
        if getattr(args, flag) != default:
            command += f" --{flag.replace('_', '-')} {getattr(args, flag)}"
    if args.only:
        command += f" --only {args.only}"
    print(
        json.dumps(
            {
                "benchmark": "api",
                "command": command,
                "machine": {
                    "python": platform.python_version(),
                    "cpus": os.cpu_count(),
                    "load_average_1min": round(os.getloadavg()[0], 2),
                },
                "controller_rate_hz": settings.rate_hz,
                "repeats": args.repeats,
                "seconds_per_load_phase": args.seconds,
                "poll_hz_per_client": args.poll_hz,
                **result,
                "goals": goals,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
