"""The drive link's timing: the 50 Hz tick over OPC UA, the round trip, the e-stop's way to
the drives and a stall's way to the station's stop, each beside the same figure on `sim`.

Prints one JSON object (and writes it to bench/results/drive.json with --write). Each
scenario runs `emma serve` as a user runs it (a subprocess, no UI), with `--drive sim` or
`--drive opc.tcp://...` of an `emma drive-sim` subprocess on loopback; the degraded ones
put a small delaying proxy (in this process) between the two: 20 ms each way, and with
`loss` 5 % of the segments held back 200 ms more, as TCP's retransmission of a lost
segment holds back everything behind it (Linux's smallest retransmission timeout). Per
scenario:

- tick_period_ms, late_ticks, missed_ticks: every tick while the arm moves back and forth
  in teleop for `--seconds` (from /api/v1/controller/timing);
- round_trip_ms: setpoint Write to the Read after it, as the link measured it (the state's
  `drive.round_trip_ms`, one sample per tick seen by polling /state every 10 ms);
- estop_to_drives_ms: `POST /api/v1/estop` sent -> the drive simulator seeing the e-stop
  flag (its `Simulation.EStopSeenAt`, on the same monotonic clock); on sim, -> the tick
  that latched it (the drives are in that tick);
- stall_to_stop_ms and _ticks: the simulator's link stalled (its StallLink answered) ->
  the first state with DRIVE LINK LOST latched (its controller clock time);
- said: every fault and stop reason the station showed while the arm moved;
- moves_refused: a move the station refused because a fault latched meanwhile (waited out
  and asked for again).

Goals (issue 28), on loopback: tick period p99 <= 22 ms and none missed; round trip p99
<= 5 ms; e-stop to the drives p99 <= 30 ms; stall to stop <= 3 ticks.

    python bench/drive.py [--stops 20] [--seconds 20] [--scenarios sim,opcua,latency,loss]
                          [--neighbour] [--feedback-timeout-ms MS] [--write]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import platform
import random
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from _serve import REPO, Neighbour, Serve, free_port, spread

from app.drive.faults import call, read

SCENARIOS = {
    "sim": {"drive": False},
    "opcua": {"drive": True},
    "latency": {"drive": True, "delay_s": 0.020},
    "loss": {"drive": True, "delay_s": 0.020, "loss": 0.05},
}


class DelayProxy:
    """A TCP proxy on loopback that delays each segment `delay_s` each way, and holds back
    a `loss` share of them (and all behind them) 200 ms more."""

    def __init__(self, upstream_port: int, delay_s: float, loss: float, seed: int = 28) -> None:
        self.port = free_port()
        self._upstream = upstream_port
        self._delay = delay_s
        self._loss = loss
        self._random = random.Random(seed)
        self._loop = asyncio.new_event_loop()
        self._ready = threading.Event()
        threading.Thread(target=self._run, name="delay-proxy", daemon=True).start()
        self._ready.wait(10)

    def _run(self) -> None:
        asyncio.set_event_loop(self._loop)
        self._loop.run_until_complete(self._serve())

    async def _serve(self) -> None:
        server = await asyncio.start_server(self._connection, "127.0.0.1", self.port)
        self._ready.set()
        async with server:
            await server.serve_forever()

    async def _connection(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            up_reader, up_writer = await asyncio.open_connection("127.0.0.1", self._upstream)
        except OSError:
            writer.close()
            return
        await asyncio.gather(
            self._pump(reader, up_writer), self._pump(up_reader, writer), return_exceptions=True
        )

    async def _pump(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        queue: asyncio.Queue[tuple[float, bytes]] = asyncio.Queue()
        sender = asyncio.ensure_future(self._send(queue, writer))
        last = 0.0
        try:
            while data := await reader.read(65536):
                release = time.monotonic() + self._delay
                if self._random.random() < self._loss:
                    release += 0.200
                last = max(last, release)  # in order: a held segment holds those behind it
                queue.put_nowait((last, data))
        finally:
            queue.put_nowait((0.0, b""))
            await sender

    async def _send(
        self, queue: asyncio.Queue[tuple[float, bytes]], writer: asyncio.StreamWriter
    ) -> None:
        while True:
            release, data = await queue.get()
            if not data:
                writer.close()
                return
            wait = release - time.monotonic()
            if wait > 0:
                await asyncio.sleep(wait)
            writer.write(data)
            await writer.drain()


class DriveSim:
    def __init__(self) -> None:
        self.port = free_port()
        self.url = f"opc.tcp://127.0.0.1:{self.port}"
        self.folder = Path(tempfile.mkdtemp(prefix="emma-bench-drive-"))
        self.log = (self.folder / "drive-sim.log").open("w")
        self.process = subprocess.Popen(
            [sys.executable, "-m", "app.cli", "drive-sim", "--port", str(self.port),
             "--state", str(self.folder / "arm.json")],
            cwd=REPO, stdout=subprocess.DEVNULL, stderr=self.log,
        )  # fmt: skip
        deadline = time.monotonic() + 60
        while "serving the drive controller" not in (self.folder / "drive-sim.log").read_text():
            if time.monotonic() > deadline or self.process.poll() is not None:
                raise SystemExit("emma drive-sim did not come up")
            time.sleep(0.1)

    def close(self) -> None:
        self.process.terminate()
        self.process.wait(30)


def _until(serve: Serve, predicate: Any, timeout_s: float) -> dict[str, Any] | None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        state = serve.state()
        if predicate(state):
            return state
        time.sleep(0.01)
    return None


def _ready_to_move(serve: Serve) -> None:
    """At rest, reset, the drives enabled (a lost link waited out)."""
    deadline = time.monotonic() + 60.0
    said = ""
    while time.monotonic() < deadline:
        state = serve.state()
        drive = state["drive"]
        latched = state["fault"] is not None or state["estop"]
        if drive is not None and drive["status"] == "ok" and not latched:
            return
        if latched and state["at_rest"] and (drive is None or drive["link"] == "up"):
            answer = serve.http.post("/api/v1/reset")
            said = answer.text if answer.status_code != 200 else said
        time.sleep(0.05)
    raise SystemExit(f"the drives did not come back: {said} {serve.state()}")


def _move(serve: Serve, sign: float, refused: list[str]) -> None:
    """Teleop toward mast roll 60 deg * sign; a refusal (a fault latched meanwhile: a link
    lost on a loaded machine) is noted in `refused`, waited out, and asked for again."""
    for _ in range(10):
        mode = serve.http.put("/api/v1/mode", json={"mode": "teleop"})
        if mode.status_code == 200:
            angles = {"angles_deg": {"mast_roll": 60.0 * sign}}
            joints = serve.http.put("/api/v1/joints", json=angles)
            if joints.status_code == 200:
                return
            mode = joints
        refused.append(f"{mode.status_code}: {mode.text[:200]}")
        _ready_to_move(serve)
    raise SystemExit(f"the station refused every move: {refused[-3:]}")


def run_scenario(
    name: str, stops: int, seconds: float, seed: int, feedback_timeout_ms: float | None = None
) -> dict[str, Any]:
    spec = SCENARIOS[name]
    rng = random.Random(seed)
    sim = DriveSim() if spec["drive"] else None
    proxy = None
    url = "sim"
    if sim is not None:
        url = sim.url
        if "delay_s" in spec:
            proxy = DelayProxy(sim.port, spec["delay_s"], spec.get("loss", 0.0))
            url = f"opc.tcp://127.0.0.1:{proxy.port}"
    env = {}
    if feedback_timeout_ms is not None:
        env["EMMA_DRIVE_FEEDBACK_TIMEOUT_MS"] = f"{feedback_timeout_ms:g}"
    serve = Serve(args=("--drive", url), env=env)
    said: set[str] = set()
    refused: list[str] = []
    try:
        serve.wait_ready()
        serve.sign_in()
        _ready_to_move(serve)
        # The tick and the round trip while the arm moves back and forth.
        since = serve.state()["tick"]
        round_trips: dict[int, float] = {}
        end = time.monotonic() + seconds
        sign = 1.0
        last_turn = 0.0
        while time.monotonic() < end:
            state = serve.state()
            if state["fault"] or state["stop_reasons"]:
                said.update([state["fault"] or "", *state["stop_reasons"]])
                _ready_to_move(serve)
            if time.monotonic() - last_turn > 3.0:
                _move(serve, sign, refused)
                sign, last_turn = -sign, time.monotonic()
            drive = state["drive"]
            if drive and drive["round_trip_ms"] is not None:
                round_trips[state["tick"]] = drive["round_trip_ms"]
            time.sleep(0.01)
        timing = serve.http.get(
            "/api/v1/controller/timing", params={"since_tick": since, "samples": True}
        ).json()
        # The e-stop's way to the drives.
        to_drives = []
        for i in range(stops):
            _ready_to_move(serve)
            _move(serve, 1.0 if i % 2 == 0 else -1.0, refused)
            time.sleep(rng.uniform(0.3, 0.7))
            sent = time.monotonic()
            body = serve.http.post("/api/v1/estop").json()
            if sim is None:
                latched = body if body["estop"] else _until(serve, lambda s: s["estop"], 5.0)
                if latched is not None:
                    to_drives.append((latched["time_s"] - sent) * 1e3)
                continue
            deadline = time.monotonic() + 5.0
            while time.monotonic() < deadline:
                (seen,) = read(sim.url, "EmmaArm.Simulation.EStopSeenAt")
                if seen >= sent:
                    to_drives.append((seen - sent) * 1e3)
                    break
                time.sleep(0.01)
        # A stall's way to the station's stop.
        stall_ms = []
        for i in range(stops if sim is not None else 0):
            _ready_to_move(serve)
            _move(serve, 1.0 if i % 2 == 0 else -1.0, refused)
            time.sleep(rng.uniform(0.3, 0.7))
            call(sim.url, "StallLink", 400)
            stalled = time.monotonic()
            state = _until(serve, lambda s: (s["fault"] or "").startswith("DRIVE LINK LOST"), 5.0)
            if state is not None:
                stall_ms.append((state["time_s"] - stalled) * 1e3)
                said.add(state["fault"])
            time.sleep(0.5)
        log = serve.log_tail()
        return {
            "drive": "sim" if sim is None else ("opcua" + (f" via {spec}" if proxy else "")),
            "tick_period_ms": spread(timing["periods_ms"]),
            "tick_duration_ms": spread(timing["durations_ms"]),
            "late_ticks": timing["late_ticks"],
            "missed_ticks": timing["missed_ticks"],
            "ticks": timing["ticks"],
            "round_trip_ms": spread(list(round_trips.values())) if round_trips else None,
            "estop_to_drives_ms": spread(to_drives),
            "estops": len(to_drives),
            "stall_to_stop_ms": spread(stall_ms) if stall_ms else None,
            "stall_to_stop_ticks": spread([ms / 20.0 for ms in stall_ms]) if stall_ms else None,
            "said": sorted(s for s in said if s),
            "moves_refused": refused,
            "controller_losses": log.count("controller lost"),
        }
    finally:
        serve.close()
        if sim is not None:
            sim.close()


def _goals(result: dict[str, Any]) -> dict[str, bool]:
    loopback = result["scenarios"].get("opcua")
    if loopback is None:
        return {}
    return {
        "tick_p99_le_22ms": loopback["tick_period_ms"]["p99"] <= 22.0,
        "no_missed_tick": loopback["missed_ticks"] == 0,
        "round_trip_p99_le_5ms": loopback["round_trip_ms"]["p99"] <= 5.0,
        "estop_to_drives_p99_le_30ms": loopback["estop_to_drives_ms"]["p99"] <= 30.0,
        "stall_to_stop_le_3_ticks": loopback["stall_to_stop_ticks"]["max"] <= 3.0,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stops", type=int, default=20)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--scenarios", default=",".join(SCENARIOS))
    parser.add_argument("--seed", type=int, default=28)
    parser.add_argument(
        "--neighbour",
        action="store_true",
        help="beside another program's CPU-bound process (the station shares its machine)",
    )
    parser.add_argument(
        "--feedback-timeout-ms",
        type=float,
        default=None,
        help="the station's drive feedback timeout (default: the station's, 35 ms); the "
        "suite's smoke run gives a loaded machine more",
    )
    parser.add_argument("--write", action="store_true", help="write bench/results/drive.json")
    args = parser.parse_args()
    names = [n.strip() for n in args.scenarios.split(",") if n.strip()]
    unknown = [n for n in names if n not in SCENARIOS]
    if unknown:
        raise SystemExit(f"unknown scenarios {unknown}; there are {', '.join(SCENARIOS)}")
    result: dict[str, Any] = {
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version()},
        "stops": args.stops,
        "seconds": args.seconds,
        "scenarios": {},
    }
    result["neighbour"] = args.neighbour
    with Neighbour(1 if args.neighbour else 0):
        for name in names:
            print(f"bench/drive.py: {name}…", file=sys.stderr, flush=True)
            result["scenarios"][name] = run_scenario(
                name, args.stops, args.seconds, args.seed, args.feedback_timeout_ms
            )
    result["goals"] = _goals(result)
    text = json.dumps(result, indent=2)
    print(text)
    if args.write:
        (REPO / "bench" / "results" / "drive.json").write_text(text + "\n")


if __name__ == "__main__":
    main()
