"""The 3-D UI's own cost: server time per scene update, messages to a browser, tick cost.

Prints one JSON object. The station runs as `emma serve` runs it (controller process at
50 Hz) with the arm moving in teleop, the UI started with `measure=True`, and one
websocket client that speaks viser's protocol (as a browser does) and counts what it is
sent. Phases, each repeated `--repeats` times (the machine is shared: medians are
reported, with min and max):

- no_ui: the controller alone (a recording subscriber only): its tick time;
- ui: the same motion with the UI and one connected client: the tick time again, the
  UI's time per scene update (one atomic block: 12 link poses, TCP, ghost, path, gizmos),
  its hand-off time in the controller's publishing path, and frames, messages and bytes
  per second to the client.

The goal of the issue: the UI adds under 1 ms to a controller tick.

    python bench/ui.py [--repeats 3] [--seconds 4]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import platform
import socket
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
TICK_GOAL_MS = 1.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _ms(values_s: list[float]) -> dict[str, float]:
    array = 1000.0 * np.asarray(values_s, dtype=float)
    if array.size == 0:
        return {"p50": float("nan"), "p99": float("nan"), "n": 0}
    return {
        "p50": round(float(np.percentile(array, 50)), 4),
        "p99": round(float(np.percentile(array, 99)), 4),
        "n": int(array.size),
    }


def _median(runs: list[dict[str, float]], key: str) -> dict[str, float]:
    values = [run[key] for run in runs]
    return {
        "median": round(statistics.median(values), 4),
        "min": round(min(values), 4),
        "max": round(max(values), 4),
    }


class TickRecorder:
    """A controller subscriber that keeps each published tick's computing time."""

    def __init__(self) -> None:
        self.durations_s: list[float] = []
        self.recording = False

    def __call__(self, state: Any) -> None:
        if self.recording:
            self.durations_s.append(float(state.tick_duration_s))


def _bench_viewer() -> Any:
    from app.access.roles import Identity

    return Identity("bench", "viewer", "session")


BENCH_VIEWER = _bench_viewer()


class ViserCounter:
    """A websocket client of the viser server that counts frames, messages and bytes."""

    def __init__(self, port: int, ticket: str) -> None:
        import viser
        from websockets.sync.client import connect

        from app.ui._admission import TICKET_HEADER

        # As the station's gateway connects a signed-in browser: with a one-time ticket.
        self._socket = connect(
            f"ws://127.0.0.1:{port}",
            subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
            additional_headers={TICKET_HEADER: ticket},
            max_size=None,
        )
        self.frames = 0
        self.messages = 0
        self.bytes = 0
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        import msgspec
        import zstandard

        decompressor = zstandard.ZstdDecompressor()
        try:
            for frame in self._socket:
                if not isinstance(frame, bytes):
                    continue
                inner_size = int.from_bytes(frame[0:8], "little")
                packed = int.from_bytes(frame[8:16], "little")
                inner = decompressor.decompress(frame[16 : 16 + packed], max_output_size=inner_size)
                count = len(msgspec.msgpack.decode(inner)["messages"])
                with self._lock:
                    self.frames += 1
                    self.messages += count
                    self.bytes += len(frame)
        except Exception:
            return

    def snapshot(self) -> tuple[int, int, int]:
        with self._lock:
            return self.frames, self.messages, self.bytes

    def close(self) -> None:
        self._socket.close()


def keep_moving(station: Any, stop: threading.Event) -> None:
    """Teleop: three joints swing, so the arm moves on every tick of every phase."""
    station.controller.set_mode("teleop")
    high = True
    while not stop.is_set():
        deg = (30.0, 20.0, 15.0) if high else (10.0, 30.0, 35.0)
        station.controller.set_joint_targets(
            {
                "stage1_pitch": np.radians(deg[0]),
                "stage2_pitch": np.radians(deg[1]),
                "stage3_pitch": np.radians(deg[2]),
            }
        )
        high = not high
        stop.wait(2.5)


def camera_phases(
    station: Any, ui: Any, record: Any, repeats: int, seconds: float
) -> dict[str, Any]:
    """The gripper camera on, in a real Chromium signed in through the station's own door:
    its pictures a second, their size, and the tick time meanwhile."""
    chromium = Path("/usr/bin/chromium")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        return {"skipped": "playwright is not installed (pip install -e '.[test]')"}
    if not chromium.exists():
        return {"skipped": "Chromium is not installed (apt-get install chromium)"}
    import io

    import uvicorn
    from PIL import Image

    from app.api.main import create_app

    app = create_app(station)
    app.state.ui = ui
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=0, log_level="warning"))
    threading.Thread(target=server.run, daemon=True).start()
    while not server.started:
        time.sleep(0.05)
    port = server.servers[0].sockets[0].getsockname()[1]
    url = f"http://127.0.0.1:{port}/login?ticket={station.gate.login_ticket()}"
    runs: list[dict[str, float]] = []
    frame_kb = 0.0
    with sync_playwright() as playwright:
        context = playwright.chromium.launch_persistent_context(
            tempfile.mkdtemp(prefix="emma-bench-chromium-"),
            executable_path=str(chromium),
            headless=True,
            viewport={"width": 800, "height": 500},
            args=["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update",
                  "--disable-sync", "--enable-unsafe-swiftshader"],
        )  # fmt: skip
        page = context.new_page()
        page.goto(url)
        page.wait_for_function("!document.body.innerText.includes('Connecting...')", timeout=60_000)
        time.sleep(3.0)
        for client_id in list(ui._sessions):
            ui.set_gripper_camera(client_id, True)
        time.sleep(3.0)  # the first pictures
        for _ in range(repeats):
            frames0, start = ui.stats.camera_frames, time.monotonic()
            tick = _ms(record(seconds))
            elapsed = time.monotonic() - start
            runs.append(
                {
                    "tick_p50_ms": tick["p50"],
                    "tick_p99_ms": tick["p99"],
                    "frames_per_s": round((ui.stats.camera_frames - frames0) / elapsed, 2),
                }
            )
        image = next(
            (s.panel.gripper_image.image for s in ui._sessions.values() if s.panel.gripper_image),
            None,
        )
        if image is not None:
            buffer = io.BytesIO()
            Image.fromarray(np.asarray(image)).save(buffer, format="JPEG", quality=75)
            frame_kb = len(buffer.getvalue()) / 1000.0
        context.close()
    server.should_exit = True
    fps = _median(runs, "frames_per_s")
    return {
        **{key: _median(runs, key) for key in runs[0]},
        "frame_size_px": [240, 180],
        "jpeg_kbytes_per_frame": round(frame_kb, 2),
        # Each picture crosses twice: rendered by the page (up), drawn in its panel (down).
        "kbytes_per_s_each_way": round(frame_kb * fps["median"], 2),
        "failures": ui.stats.camera_failures,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=4.0)
    args = parser.parse_args()
    sys.path.insert(0, str(REPO))

    from app.settings import load_settings
    from app.station import Station
    from app.ui import start_ui

    data = Path(tempfile.mkdtemp(prefix="emma-bench-ui-"))
    station = Station(load_settings(data=data, ui=False))
    station.start()
    if not station.wait_ready(600.0):
        raise SystemExit(f"the station did not get ready: {station.controller_health()}")
    ticks = TickRecorder()
    unsubscribe = station.controller.subscribe(ticks)
    stop_moving = threading.Event()
    mover = threading.Thread(target=keep_moving, args=(station, stop_moving), daemon=True)
    mover.start()

    def record(seconds: float) -> list[float]:
        ticks.durations_s = []
        ticks.recording = True
        time.sleep(seconds)
        ticks.recording = False
        return ticks.durations_s

    no_ui: list[dict[str, float]] = []
    with_ui: list[dict[str, float]] = []
    try:
        time.sleep(1.0)
        for _ in range(args.repeats):
            tick = _ms(record(args.seconds))
            no_ui.append({"tick_p50_ms": tick["p50"], "tick_p99_ms": tick["p99"]})
        # viser prints a banner on stdout; this benchmark's stdout is its JSON.
        with contextlib.redirect_stdout(sys.stderr):
            ui = start_ui(station, port=_free_port(), measure=True)
        counter = ViserCounter(ui.port, ui.admission.issue(BENCH_VIEWER))
        time.sleep(2.0)  # the scene's first, large messages go out here
        assert ui.stats is not None
        for _ in range(args.repeats):
            ui.stats.clear()
            before = counter.snapshot()
            start = time.monotonic()
            tick = _ms(record(args.seconds))
            elapsed = time.monotonic() - start
            after = counter.snapshot()
            update = _ms(list(ui.stats.update_s))
            handoff = _ms(list(ui.stats.handoff_s))
            with_ui.append(
                {
                    "tick_p50_ms": tick["p50"],
                    "tick_p99_ms": tick["p99"],
                    "update_p50_ms": update["p50"],
                    "update_p99_ms": update["p99"],
                    "updates_per_s": round(ui.stats.updates / elapsed, 2),
                    "handoff_p50_ms": handoff["p50"],
                    "handoff_p99_ms": handoff["p99"],
                    "frames_per_s": round((after[0] - before[0]) / elapsed, 2),
                    "messages_per_s": round((after[1] - before[1]) / elapsed, 2),
                    "kbytes_per_s": round((after[2] - before[2]) / elapsed / 1000.0, 2),
                }
            )
        counter.close()
        camera = camera_phases(station, ui, record, args.repeats, args.seconds)
        with contextlib.redirect_stdout(sys.stderr):
            ui.stop()
    finally:
        stop_moving.set()
        mover.join(timeout=5.0)
        unsubscribe()
        station.close()

    tick_no_ui = _median(no_ui, "tick_p50_ms")
    tick_ui = _median(with_ui, "tick_p50_ms")
    handoff_p99 = _median(with_ui, "handoff_p99_ms")
    added_ms = round(tick_ui["median"] - tick_no_ui["median"], 4)
    result = {
        "benchmark": "ui",
        "machine": {"python": platform.python_version(), "cpus": _cpus()},
        "controller_rate_hz": station.settings.rate_hz,
        "repeats": args.repeats,
        "seconds_per_phase": args.seconds,
        "no_ui": {k: _median(no_ui, k) for k in no_ui[0]},
        "ui": {k: _median(with_ui, k) for k in with_ui[0]},
        "ui_adds_to_tick_p50_ms": added_ms,
        "gripper_camera": camera,
        "goal": {
            "ui_adds_under_ms": TICK_GOAL_MS,
            # The UI's only work in the controller's publishing path is the hand-off; the
            # tick difference also holds the GIL the UI thread takes from the loop.
            "met": bool(added_ms < TICK_GOAL_MS and handoff_p99["median"] < TICK_GOAL_MS),
        },
    }
    print(json.dumps(result, indent=2))


def _cpus() -> int:
    import os

    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


if __name__ == "__main__":
    main()
