"""What the flight recorder costs the controller, and what its recordings take and give.

Prints one JSON object (and writes it with --out). Parts:

- publish: the only work recording adds on the tick's thread, publishing the tick's
  pickled state into the recorder's ring (`StateBoard.publish`), per state, timed in this
  process on real states of an arm in motion; the station's board publish of the same
  bytes (done every tick with or without recording) beside it, the peer.
- ticks: two `emma serve` at once, the same in every way but `EMMA_RECORDING` (false,
  true), each following a new robotic target every 20 ms, for --seconds: the tick's
  period and computing time (every tick, `/api/v1/controller/timing`), late and missed
  ticks; alone, and beside a CPU-bound program of another kind. What recording adds is
  the difference of the two, measured in one run on the same machine at the same time.
- size: MB per hour at 50 Hz, from the recording the "on" station made (its file's bytes
  per state × 50 × 3600).
- hour: a 1-hour recording (180 000 states at 50 Hz, an arm in motion, the example world)
  written offline with the recorder's own code; the time to open it (`app.replay`'s
  index) and to seek to a random time (the state there shown), and the replay's frame
  rate at 1× and 10×.

Goals (issue 29): tick p99 added <= 0.1 ms; a seek <= 200 ms.

    python bench/recording.py [--seconds 60] [--hour-states 180000] [--out FILE]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import pickle
import platform
import shutil
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
from _serve import REPO, Loads, Neighbour, Serve, replan, spread

sys.path.insert(0, str(REPO))

from app.control.board import StateBoard
from app.recorder.files import recordings
from app.recorder.process import open_recorder
from app.recorder.read import about
from emma import default_model
from emma.control.clock import FakeClock
from emma.control.controller import Controller
from emma.control.state import ControllerState
from emma.world.file import load_world

GOALS = {"tick_p99_added_ms": 0.1, "seek_ms": 200.0}
RATE_HZ = 50.0
EXAMPLE_WORLD = REPO / "worlds" / "example-tank.toml"


# ---------------------------------------------------------------------- states in motion


class Motion:
    """An arm in teleop on a fake clock, its joint targets swinging (every joint moves),
    one state per tick: what a recording holds of a working arm."""

    def __init__(self) -> None:
        self.controller = Controller(default_model(), None, clock=FakeClock())
        self.controller.set_mode("teleop")
        self._home = self.controller.state.q11_commanded.copy()
        self._tick = 0

    def next(self) -> ControllerState:
        if self._tick % 25 == 0:
            phase = self._tick / RATE_HZ
            swing = np.radians(8.0) * np.sin(0.2 * phase + np.arange(self._home.size))
            self.controller.set_joint_targets(self._home + swing)
        self._tick += 1
        return self.controller.run_ticks(1)


# ---------------------------------------------------------------------- publish


def publish_cost(states: int) -> dict[str, Any]:
    """Each state's publish into the ring, and into the board beside it (the peer)."""
    motion = Motion()
    data = [pickle.dumps(motion.next(), protocol=pickle.HIGHEST_PROTOCOL) for _ in range(500)]
    ring, board = StateBoard.create_ring(), StateBoard.create()
    ring_us: list[float] = []
    board_us: list[float] = []
    for k in range(states):
        blob = data[k % len(data)]
        t0 = time.perf_counter_ns()
        board.publish(blob)
        t1 = time.perf_counter_ns()
        ring.publish(blob)
        t2 = time.perf_counter_ns()
        board_us.append((t1 - t0) / 1e3)
        ring_us.append((t2 - t1) / 1e3)
    return {
        "state_bytes": round(statistics.median(len(d) for d in data)),
        "ring_publish_us": spread(ring_us),
        "board_publish_us": spread(board_us),
        "ring_over_board_p50": round(
            statistics.median(ring_us) / max(statistics.median(board_us), 1e-9), 2
        ),
    }


# ---------------------------------------------------------------------- ticks


def _timing(serve: Serve, since: int) -> dict[str, Any]:
    timing = serve.http.get(
        "/api/v1/controller/timing", params={"since_tick": since, "samples": True}
    ).json()
    return {
        "tick_period_ms": spread(timing["periods_ms"]),
        "tick_duration_ms": spread(timing["durations_ms"]),
        "late_ticks": timing["late_ticks"],
        "missed_ticks": timing["missed_ticks"],
        "ticks": timing["ticks"],
    }


def ticks(seconds: float, neighbour: bool) -> dict[str, Any]:
    """Two stations at once, recording off and on, each re-planning a robotic target."""
    stations = {
        "off": Serve(env={"EMMA_RECORDING": "false"}),
        "on": Serve(env={"EMMA_RECORDING": "true"}),
    }
    try:
        for serve in stations.values():
            serve.wait_ready()
        tokens = {name: serve.sign_in() for name, serve in stations.items()}
        for serve in stations.values():
            serve.http.put("/api/v1/mode", json={"mode": "robotic"}).raise_for_status()
        since = {name: int(serve.state()["tick"]) for name, serve in stations.items()}
        loads = Loads([(f"replan_{n}", replan, (stations[n].url, tokens[n])) for n in stations])
        try:
            if neighbour:
                with Neighbour():
                    time.sleep(seconds)
            else:
                time.sleep(seconds)
        finally:
            rates = loads.close()
        result: dict[str, Any] = {
            name: _timing(serve, since[name]) for name, serve in stations.items()
        }
        result["targets_per_s"] = rates
        for key in ("tick_period_ms", "tick_duration_ms"):
            on, off = result["on"][key], result["off"][key]
            result[f"{key.removesuffix('_ms')}_p99_added_ms"] = round(on["p99"] - off["p99"], 3)
        recorded = recordings(stations["on"].data / "recordings")
        stations["on"].http.close()
        stations["on"].process.terminate()  # the file closed cleanly: its summary
        stations["on"].process.wait(60)
        summaries = [about(p) for p in recorded]
        states = sum(s.states for s in summaries)
        size = sum(s.bytes for s in summaries)
        result["recorded"] = {
            "files": len(summaries),
            "states": states,
            "bytes": size,
            "mb_per_hour_at_50hz": round(size / max(states, 1) * RATE_HZ * 3600 / 1e6, 1),
        }
        return result
    finally:
        for serve in stations.values():
            serve.close()


# ---------------------------------------------------------------------- an hour


def write_hour(folder: Path, states: int) -> tuple[Path, float]:
    """A recording of `states` states (50 Hz) of an arm in motion in the example world,
    written by the recorder's own code; its path and the seconds it took."""
    ring = StateBoard.create_ring()
    recorder = open_recorder(
        ring, default_model(), time.time() - 3600.0, folder, max_bytes=10**12,
        file_bytes=10**12, file_seconds=10**9,
    )  # fmt: skip
    files = recorder.files
    assert files is not None
    recorder.set_world(load_world(EXAMPLE_WORLD))
    motion = Motion()
    started = time.perf_counter()
    for k in range(states):
        ring.publish(pickle.dumps(motion.next(), protocol=pickle.HIGHEST_PROTOCOL))
        if k % 64 == 63:
            recorder.poll()
    recorder.poll()
    files.close()
    (path,) = recordings(folder)
    return path, time.perf_counter() - started


def _open_cold_ms(path: Path) -> float:
    """The time to open `path` for replay with its pages dropped from the system's cache
    first (as on the first open after a reboot: read from the disk)."""
    from app.replay import open_recording

    with path.open("rb") as stream:
        os.fsync(stream.fileno())
        os.posix_fadvise(stream.fileno(), 0, 0, os.POSIX_FADV_DONTNEED)
    started = time.perf_counter()
    recording = open_recording(path)
    opened = (time.perf_counter() - started) * 1e3
    recording.close()
    return round(opened, 1)


def hour(states: int, seeks: int, seed: int, play_s: float) -> dict[str, Any]:
    from app.replay import measure_replay  # the replay's own index and player

    folder = Path(tempfile.mkdtemp(prefix="emma-bench-recording-"))
    try:
        path, written_s = write_hour(folder, states)
        with contextlib.redirect_stdout(sys.stderr):  # viser's banner: stdout is the JSON
            replay = measure_replay(path, seeks=seeks, seed=seed, play_s=play_s)
        cold_ms = _open_cold_ms(path)
        size = path.stat().st_size
        return {
            "states": states,
            "seconds_recorded": round(states / RATE_HZ, 1),
            "bytes": size,
            "mb_per_hour_at_50hz": round(size / states * RATE_HZ * 3600 / 1e6, 1),
            "write_s": round(written_s, 1),
            "write_us_per_state": round(written_s / states * 1e6, 1),
            **replay,
            "open_cold_ms": cold_ms,
        }
    finally:
        shutil.rmtree(folder, ignore_errors=True)


# ---------------------------------------------------------------------- main


def _goals(result: dict[str, Any]) -> dict[str, bool]:
    cases = result.get("ticks", {})
    added = [case["tick_period_p99_added_ms"] for case in cases.values()]
    out = {}
    if "publish" in result:
        publish_p99_ms = result["publish"]["ring_publish_us"]["p99"] / 1e3
        out["publish_p99_under_0.1_ms"] = publish_p99_ms <= GOALS["tick_p99_added_ms"]
    if added:
        out["tick_period_p99_added_under_0.1_ms"] = max(added) <= GOALS["tick_p99_added_ms"]
    if "hour" in result:
        out["seek_p99_under_200_ms"] = result["hour"]["seek_ms"]["p99"] <= GOALS["seek_ms"]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=60.0, help="each ticks case's length")
    parser.add_argument("--publishes", type=int, default=50_000)
    parser.add_argument("--hour-states", type=int, default=int(RATE_HZ * 3600))
    parser.add_argument("--seeks", type=int, default=50)
    parser.add_argument("--play-seconds", type=float, default=5.0, help="each replay rate's run")
    parser.add_argument("--parts", default="publish,ticks,hour")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    parts = set(args.parts.split(","))
    result: dict[str, Any] = {
        "benchmark": "recording",
        "machine": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "load_1min": round(os.getloadavg()[0], 2),
        },
        "goals": GOALS,
    }
    if "publish" in parts:
        result["publish"] = publish_cost(args.publishes)
    if "ticks" in parts:
        result["ticks"] = {
            "alone": ticks(args.seconds, neighbour=False),
            "beside_a_cpu_bound_program": ticks(args.seconds, neighbour=True),
        }
    if "hour" in parts:
        result["hour"] = hour(args.hour_states, args.seeks, args.seed, args.play_seconds)
    result["goals_met"] = _goals(result)
    text = json.dumps(result, indent=2)
    print(text)
    if args.out is not None:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    threading.current_thread().name = "bench-recording"
    main()
