"""Servo jogging: how fast a jog starts, how well the TCP follows it, what a tick costs.

Prints one JSON object (and writes it with --out). Two parts:

- **The controller in this process, on a fake clock** (the figures of the motion itself,
  machine-independent but for the tick's cost): jogs from random starts in the default
  table's workspace, in random directions of the three frames at the three speeds of the
  jog pad, each held for 3 s:
  - tracking: once up to speed, the commanded TCP's speed against the command (relative
    error); in the tank's and the tool's frame (a straight line) the commanded and the
    measured TCP's (the drives' lag) greatest distance from the line, in inches per foot
    travelled; in every frame the cross-track: each tick's step off the direction
    commanded at that tick, summed (round the mast the commanded motion is a circle);
  - tick_ms: the tick's computing time while jogging (`tick_duration_s`, perf_counter),
    in open space and while the jog is held at an edge of what the arm can do, alone and
    beside a CPU-bound program of another program (the station shares its machine).
- **`emma serve` (the controller in its own process) on loopback**: a script's websocket
  (`/api/v1/servo`) sends a jog command at a random moment while the arm rests; latency is
  from the send to the first tick whose commanded joints move (its controller time, on
  the same monotonic clock, from the state stream), in ms and in ticks; the websocket's
  answer time; and the controller process's tick cost and period while jogging
  (`/api/v1/controller/timing`): over the whole run (every jog's start and let-go among
  them: their first tick computes afresh) and over a jog held for 8 s at the jog pad's
  rate, its direction turned every 2 s (the other ticks use the request made in the
  slack after the tick before).

Goals (issue 30): input to the first moving tick p99 <= 2 ticks (40 ms at 50 Hz) on
loopback; the tick's cost p99 <= 2 ms while servoing; the TCP within 0.1 in of its line
per foot travelled and at the commanded speed once accelerated.

MoveIt Servo (ROS) publishes no latency or tracking figures; its defaults are a
publish_period of 0.034 s (a command acts within one to two periods: 34 to 68 ms) and an
incoming_command_timeout of 0.1 s (here: 50 Hz ticks and a 0.2-s dead-man).

    python bench/servo.py [--jogs 60] [--starts 40] [--out bench/results/servo.json]
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
from _serve import REPO, Neighbour, Serve, bearer, spread

from emma import Controller, ControllerSettings, TableIK, default_model
from emma.control.clock import FakeClock
from emma.control.warmup import warm_up
from emma.tables.table import load_table

SPEEDS = {"fine": 0.05, "normal": 0.25, "fast": 0.75}
FRAMES = ("tank", "cylindrical", "tool")
HOLD_S = 3.0
GOALS = {"first_moving_tick_p99_ticks": 2.0, "tick_p99_ms": 2.0, "line_in_per_ft": 0.1}


def _line_error(points: np.ndarray, start: np.ndarray, direction: np.ndarray) -> np.ndarray:
    d = direction / np.linalg.norm(direction)
    offset = points - start
    return np.linalg.norm(offset - (offset @ d)[:, None] * d, axis=-1)


def _cross_track(steps: np.ndarray, wish: np.ndarray) -> np.ndarray:
    """Each tick's TCP step `(N, 3)` off the direction commanded at that tick `(N, 3)` (ft):
    round the mast the commanded direction turns with the TCP, so this, summed over the
    jog, is its departure from the commanded motion in every frame."""
    d = wish / np.maximum(np.linalg.norm(wish, axis=-1, keepdims=True), 1e-12)
    return np.linalg.norm(steps - np.sum(steps * d, axis=-1, keepdims=True) * d, axis=-1)


def in_process(jogs: int, seed: int) -> dict[str, Any]:
    """Jogs on a fake clock: tracking, and the tick's cost in open space and at edges."""
    model = default_model()
    ik = TableIK(model, load_table(REPO / "tables" / "default.npz", model))
    warm_up(model, ik)  # as every process of the station does before it says ready
    settings = ControllerSettings()
    rng = np.random.default_rng(seed)
    dt = 1.0 / 50.0
    speed_error: list[float] = []
    line_in_per_ft: list[float] = []
    measured_in_per_ft: list[float] = []
    cross_in_per_ft: list[float] = []
    open_ms: list[float] = []
    edge_ms: list[float] = []
    held_jogs = 0
    done = 0
    while done < jogs:
        r, phi, z = rng.uniform(16.0, 34.0), rng.uniform(-math.pi, math.pi), rng.uniform(3, 27)
        start = np.array([r * math.cos(phi), r * math.sin(phi), z])
        answer = ik.solve(start)
        if not bool(answer.ok):
            continue
        frame = FRAMES[done % 3]
        name = list(SPEEDS)[(done // 3) % 3]
        speed = SPEEDS[name]
        v = rng.normal(size=3)
        v *= speed / np.linalg.norm(v)
        controller = Controller(model, ik, clock=FakeClock(), initial_q=answer.q)
        controller.set_mode("robotic")
        controller.run_ticks(2)
        p0 = np.array(controller.state.tcp_commanded_ft)
        states = []
        for _ in range(int(HOLD_S / dt)):
            controller.servo(v, frame=frame)
            states.append(controller.run_ticks(1))
        done += 1
        held = [s.servo.held for s in states]
        for s, h in zip(states, held, strict=True):
            (open_ms if h is None else edge_ms).append(s.tick_duration_s * 1e3)
        if any(h is not None for h in held):
            held_jogs += 1
            continue  # tracking is judged on jogs that nothing held
        ramp = math.ceil(speed / settings.servo_acceleration_ft_s2 / dt) + 1
        tcp = np.array([s.tcp_commanded_ft for s in states])
        measured = np.array([s.tcp_ft for s in states])
        steady = np.linalg.norm(np.diff(tcp[ramp:], axis=0), axis=-1) / dt
        speed_error.append(float(np.max(np.abs(steady / speed - 1.0))))
        travelled = float(np.linalg.norm(tcp[-1] - p0)) if frame != "cylindrical" else 0.0
        wish = np.array([s.servo.commanded_ft_s for s in states])
        steps = np.diff(np.vstack([p0, tcp]), axis=0)
        along = np.linalg.norm(steps, axis=-1).sum()
        cross_in_per_ft.append(float(_cross_track(steps, wish).sum() * 12 / along))
        if frame != "cylindrical":  # a straight line: its distance from it
            direction = wish[-1]
            line_in_per_ft.append(float(_line_error(tcp, p0, direction).max() * 12 / travelled))
            measured_in_per_ft.append(
                float(_line_error(measured, p0, direction).max() * 12 / travelled)
            )
    return {
        "jogs": jogs,
        "jogs_held_by_an_edge": held_jogs,
        "speed_relative_error": spread(speed_error, 9),
        "line_in_per_ft": spread(line_in_per_ft, 6),
        "measured_line_in_per_ft": spread(measured_in_per_ft, 6),
        "cross_track_in_per_ft": spread(cross_in_per_ft, 6),
        "tick_ms_open": spread(open_ms),
        "tick_ms_at_edges": spread(edge_ms),
    }


def against_serve(starts: int, seed: int) -> dict[str, Any]:
    """`emma serve` on loopback: input to first moving tick, answers, the tick's cost."""
    import httpx
    import websockets.sync.client

    rng = np.random.default_rng(seed)
    serve = Serve(ui=False)
    try:
        serve.wait_ready()
        token = serve.sign_in()
        http = serve.http
        state = http.get("/api/v1/state").json()
        if state["estop"]:
            http.post("/api/v1/reset")
        http.put("/api/v1/mode", json={"mode": "robotic"})
        ticks: dict[int, tuple[float, bool]] = {}
        lock = threading.Lock()
        stop = threading.Event()

        def stream() -> None:
            with (
                httpx.Client(base_url=serve.url, timeout=None, headers=bearer(token)) as sse,
                sse.stream("GET", "/api/v1/state/stream", params={"rate_hz": 50}) as r,
            ):
                for line in r.iter_lines():
                    if stop.is_set():
                        return
                    if line.startswith("data:") and '"tick"' in line:
                        body = json.loads(line[5:])
                        moving = any(abs(v) > 0 for v in body["velocities_deg_s"])
                        with lock:
                            ticks[body["tick"]] = (body["time_s"], moving)

        reader = threading.Thread(target=stream, daemon=True)
        reader.start()
        time.sleep(1.0)
        latency_ms: list[float] = []
        latency_ticks: list[float] = []
        answer_ms: list[float] = []
        first_tick = None
        url = serve.url.replace("http://", "ws://") + "/api/v1/servo"
        with websockets.sync.client.connect(url, additional_headers=bearer(token)) as socket:
            for k in range(starts):
                _wait_rest(http)
                time.sleep(rng.uniform(0.0, 0.02))
                direction = (0.0, 0.0, 0.25 if k % 2 == 0 else -0.25)
                sent = time.monotonic()
                socket.send(json.dumps({"velocity_ft_s": direction}))
                reply = json.loads(socket.recv())
                answer_ms.append((time.monotonic() - sent) * 1e3)
                if "tick" not in reply:
                    raise SystemExit(f"refused: {reply}")
                first_tick = reply["tick"] if first_tick is None else first_tick
                moved = _first_moving(ticks, lock, reply["tick"], sent)
                for _ in range(10):  # hold it half a second, then let go
                    time.sleep(0.05)
                    socket.send(json.dumps({"velocity_ft_s": direction}))
                    socket.recv()
                socket.send(json.dumps({"velocity_ft_s": [0.0, 0.0, 0.0]}))
                socket.recv()
                if moved is not None:
                    latency_ms.append((moved - sent) * 1e3)
                    latency_ticks.append((moved - sent) / 0.02)
            # A held jog, as an operator's: 25 commands a second for 8 s, the direction
            # turned every 2 s (each turn is a tick that computes afresh).
            _wait_rest(http)
            held_from = http.get("/api/v1/state").json()["tick"]
            for k in range(200):
                turn = (0.2, 0.0, 0.1) if (k // 50) % 2 == 0 else (0.0, 0.2, -0.1)
                socket.send(json.dumps({"velocity_ft_s": turn, "frame": "cylindrical"}))
                socket.recv()
                time.sleep(0.04)
            held_to = http.get("/api/v1/state").json()["tick"]
            socket.send(json.dumps({"velocity_ft_s": [0.0, 0.0, 0.0]}))
            socket.recv()
        stop.set()
        timing = http.get(
            "/api/v1/controller/timing",
            params={"since_tick": first_tick or 0, "samples": True},
        ).json()
        held = http.get(
            "/api/v1/controller/timing", params={"since_tick": held_from, "samples": True}
        ).json()
        held_ms = held["durations_ms"][: max(0, held_to - held_from)]
        return {
            "starts": starts,
            "first_moving_tick_ms": spread(latency_ms),
            "first_moving_tick_ticks": spread(latency_ticks),
            "websocket_answer_ms": spread(answer_ms),
            "controller_tick_ms": {k: timing["duration_ms"][k] for k in ("p50", "p99", "max")},
            "controller_tick_ms_held_jog": spread(held_ms),
            "controller_period_ms": {k: timing["period_ms"][k] for k in ("p50", "p99", "max")},
            "late_ticks": timing.get("late_ticks"),
            "missed_ticks": timing.get("missed_ticks"),
        }
    finally:
        serve.close()


def _wait_rest(http: Any, timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        state = http.get("/api/v1/state").json()
        if state["at_rest"] and (state["servo"] is None or not state["servo"]["active"]):
            return
        time.sleep(0.05)
    raise SystemExit("the arm did not come to rest")


def _first_moving(
    ticks: dict[int, tuple[float, bool]], lock: threading.Lock, after: int, sent: float
) -> float | None:
    """Controller time of the first tick after `after` whose commanded joints move."""
    deadline = time.monotonic() + 2.0
    while time.monotonic() < deadline:
        with lock:
            found = sorted((t, s) for t, s in ticks.items() if t > after and s[1])
        if found:
            return float(found[0][1][0])
        time.sleep(0.01)
    return None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--jogs", type=int, default=60)
    parser.add_argument("--starts", type=int, default=40)
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    alone = in_process(args.jogs, args.seed)
    with Neighbour():
        beside = in_process(args.jogs, args.seed)
    serve = against_serve(args.starts, args.seed)
    with Neighbour():
        serve_beside = against_serve(args.starts, args.seed + 1)
    met = {
        "first_moving_tick_p99_ticks": serve["first_moving_tick_ticks"]["p99"] is not None
        and serve["first_moving_tick_ticks"]["p99"] <= GOALS["first_moving_tick_p99_ticks"],
        "tick_p99_ms": alone["tick_ms_open"]["p99"] <= GOALS["tick_p99_ms"]
        and serve["controller_tick_ms_held_jog"]["p99"] <= GOALS["tick_p99_ms"],
        "line_in_per_ft": alone["line_in_per_ft"]["max"] <= GOALS["line_in_per_ft"]
        and alone["cross_track_in_per_ft"]["max"] <= GOALS["line_in_per_ft"],
    }
    result = {
        "machine": {"cpus": _cpus(), "python": platform.python_version()},
        "goals": GOALS,
        "goals_met": met,
        "in_process": {"alone": alone, "beside_a_cpu_bound_program": beside},
        "serve": {"alone": serve, "beside_a_cpu_bound_program": serve_beside},
        "moveit_servo_defaults": {
            "publish_period_s": 0.034,
            "incoming_command_timeout_s": 0.1,
            "published_latency_or_tracking_figures": None,
        },
    }
    text = json.dumps(result, indent=2)
    print(text)
    if args.out is not None:
        args.out.write_text(text + "\n")


def _cpus() -> int:
    import os

    return len(os.sched_getaffinity(0))


if __name__ == "__main__":
    main()
