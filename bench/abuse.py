"""The stop under abuse: e-stop latency, `GET /state` and the tick while the web tier is
attacked, with another program's CPU-bound process on the same cores.

Prints one JSON object. `emma serve` runs as a user runs it (a subprocess, with its UI);
the attackers run in processes of their own at nice 10 (in the field they are other
machines), the neighbour (`bench/_serve.py: Neighbour`) at the normal priority. For each
scenario, `--stops` times: the arm is at rest (or set moving, where the scenario says so),
`POST /api/v1/estop` is sent on a new connection at a random moment, and

- answer_ms: request sent -> its HTTP answer;
- latched_ms: request sent -> the controller's tick that latched it (the first state that
  shows the e-stop, stamped on the controller's monotonic clock, the sender's clock);
- seen_ms: request sent -> a watcher on `GET /state/stream` sees the latched state;

and over the scenario: `GET /state` of a signed-in operator every 50 ms (state_ms), the
tick periods, late and missed ticks from `/api/v1/controller/timing` (every tick).

Scenarios (each beside the neighbour):

- idle: nothing else;
- brute_force: 4 threads sending wrong passwords to `/login` as fast as answered;
- ui_sockets: 70 signed-in UI websockets (viser's protocol, through the gateway) reading
  the scene while the arm moves (teleop);
- plots_and_ik: 4 clients fetching `plot.png` of the tables, 4 sending 10 000-point `/ik`;
- slow_connections: 200 idle keep-alive connections and 200 sending their headers a byte
  every 2 s (slowloris), each opened again when the station closes it;
- big_frame: a signed-in viewer sending one 60 MiB websocket frame, again and again;
- all: every load at once, the arm moving.

Goals (issue 26): e-stop answered <= 50 ms p99 and latched <= 40 ms p99 in every
scenario; `GET /state` <= 20 ms p99; tick period p99 <= 22 ms, no missed tick.

    python bench/abuse.py [--stops 100] [--scenarios idle,brute_force,...] [--no-neighbour]
"""

from __future__ import annotations

import argparse
import asyncio
import http.client
import json
import math
import os
import platform
import threading
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np
from _serve import REPO, Loads, Neighbour, Serve, bearer, count, spread

SCENARIOS = (
    "idle",
    "brute_force",
    "ui_sockets",
    "plots_and_ik",
    "slow_connections",
    "big_frame",
    "all",
)
MOVING = frozenset({"ui_sockets", "all"})
GOALS = {
    "answer_p99_ms": 50.0,
    "latched_p99_ms": 40.0,
    "state_p99_ms": 20.0,
    "tick_period_p99_ms": 22.0,
    "missed_ticks": 0,
}
UI_SOCKETS = 70
SLOW_CONNECTIONS = 400
BIG_FRAME_BYTES = 60 * 1024 * 1024


def _viser_protocol() -> str:
    import viser

    return f"viser-v{viser.__version__}"


# ---------------------------------------------------------------------- attackers


def brute_force(url: str, stop: Any, counter: Any, threads: int = 4) -> None:
    def attempt(worker: int) -> None:
        with httpx.Client(base_url=url, timeout=60.0) as http:
            i = 0
            while not stop.is_set():
                i += 1
                try:
                    http.post(
                        "/login",
                        data={"user": "ana", "password": f"guess-{worker}-{i}"},
                        headers={"accept": "application/json"},
                    )
                except httpx.HTTPError:
                    time.sleep(0.01)
                count(counter)

    workers = [threading.Thread(target=attempt, args=(i,)) for i in range(threads)]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join()


def ui_sockets(url: str, cookies: list[str], stop: Any, counter: Any) -> None:
    import websockets
    import websockets.asyncio.client

    ws_url = url.replace("http", "ws", 1) + "/"
    protocol = _viser_protocol()

    async def one(cookie: str) -> None:
        while not stop.is_set():
            try:
                async with websockets.asyncio.client.connect(
                    ws_url,
                    subprotocols=[protocol],  # type: ignore[list-item]
                    additional_headers={"Cookie": cookie, "Origin": url},
                    max_size=None,
                    open_timeout=30,
                ) as socket:
                    while not stop.is_set():
                        try:
                            await asyncio.wait_for(socket.recv(), timeout=0.5)
                        except TimeoutError:
                            continue
                        count(counter)
            except (OSError, websockets.WebSocketException, TimeoutError):
                await asyncio.sleep(0.5)

    async def run() -> None:
        await asyncio.gather(*(one(cookie) for cookie in cookies))

    asyncio.run(run())


def plots(url: str, token: str, stop: Any, counter: Any) -> None:
    with httpx.Client(base_url=url, timeout=300.0, headers=bearer(token)) as http:
        names = [t["name"] for t in http.get("/api/v1/tables").json()]
        i = 0
        while not stop.is_set():
            http.get(f"/api/v1/tables/{names[i % len(names)]}/plot.png")
            i += 1
            count(counter)


def ik_flood(url: str, token: str, stop: Any, counter: Any) -> None:
    rng = np.random.default_rng(os.getpid())
    r, phi = rng.uniform(15.0, 36.0, 10_000), rng.uniform(-math.pi, math.pi, 10_000)
    points = np.stack([r * np.cos(phi), r * np.sin(phi), rng.uniform(1.0, 29.0, 10_000)], -1)
    body = json.dumps({"points_ft": points.round(3).tolist()}).encode()
    headers = {"content-type": "application/json"}
    with httpx.Client(base_url=url, timeout=300.0, headers=bearer(token)) as http:
        while not stop.is_set():
            try:
                http.post("/api/v1/ik", content=body, headers=headers)
            except httpx.HTTPError:
                time.sleep(0.1)
            count(counter)


ATTACKER = "127.0.0.2"
"""The slow clients' own address (loopback has all of 127/8): in the field an attacker has
an address of its own, and the station's limits per address fall on it, not on the
operators (the bench's own requests come from 127.0.0.1)."""


def slow_connections(url: str, stop: Any, counter: Any) -> None:
    host, port = "127.0.0.1", int(url.rsplit(":", 1)[1])
    source = (ATTACKER, 0)
    request = b"GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"

    async def idle() -> None:
        while not stop.is_set():
            try:
                reader, writer = await asyncio.open_connection(host, port, local_addr=source)
                writer.write(request)
                await writer.drain()
                await reader.read(65536)  # the answer; then the connection idles
                while not stop.is_set() and not reader.at_eof():
                    try:
                        await asyncio.wait_for(reader.read(1), timeout=0.5)
                    except TimeoutError:
                        continue
                writer.close()
            except OSError:
                await asyncio.sleep(0.5)
            count(counter)  # closed by the station (or refused): opened again

    async def slowloris() -> None:
        while not stop.is_set():
            try:
                reader, writer = await asyncio.open_connection(host, port, local_addr=source)
                writer.write(b"GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ")
                while not stop.is_set() and not reader.at_eof():
                    writer.write(b"a")
                    await writer.drain()
                    try:
                        await asyncio.wait_for(reader.read(1), timeout=2.0)
                    except TimeoutError:
                        continue
                writer.close()
            except OSError:
                await asyncio.sleep(0.5)
            count(counter)

    async def run() -> None:
        half = SLOW_CONNECTIONS // 2
        await asyncio.gather(*[idle() for _ in range(half)], *[slowloris() for _ in range(half)])

    asyncio.run(run())


def big_frame(url: str, cookie: str, stop: Any, counter: Any) -> None:
    import websockets
    import websockets.asyncio.client

    ws_url = url.replace("http", "ws", 1) + "/"
    frame = os.urandom(1024) * (BIG_FRAME_BYTES // 1024)

    async def run() -> None:
        while not stop.is_set():
            try:
                async with websockets.asyncio.client.connect(
                    ws_url,
                    subprotocols=[_viser_protocol()],  # type: ignore[list-item]
                    additional_headers={"Cookie": cookie, "Origin": url},
                    max_size=None,
                    open_timeout=30,
                    write_limit=2**28,
                ) as socket:
                    await socket.send(frame)
                    count(counter)
                    await asyncio.wait_for(socket.wait_closed(), timeout=10.0)
            except (OSError, websockets.WebSocketException, TimeoutError):
                pass
            await asyncio.sleep(0.2)

    asyncio.run(run())


def loads_of(name: str, serve: Serve, token: str) -> list[tuple[str, Any, tuple[Any, ...]]]:
    url = serve.url
    parts: dict[str, list[tuple[str, Any, tuple[Any, ...]]]] = {
        "brute_force": [("sign_in_attempts", brute_force, (url,))],
        "ui_sockets": [
            ("ui_messages", ui_sockets, (url, cookies))
            for cookies in _split([serve.session_cookie(f"v{i}", "viewer") for i in range(70)], 2)
        ],
        "plots_and_ik": [("plots", plots, (url, token))] * 4 + [("ik", ik_flood, (url, token))] * 4,
        "slow_connections": [("slow_reopened", slow_connections, (url,))],
        "big_frame": [("big_frames", big_frame, (url, serve.session_cookie("big", "viewer")))],
    }
    if name == "all":
        return [load for key in parts for load in parts[key]]
    return parts.get(name, [])


def _split(items: list[str], parts: int) -> list[list[str]]:
    return [items[i::parts] for i in range(parts)]


# ---------------------------------------------------------------------- watchers


def _read_states(port: int, token: str, stop: Any, out: Any) -> None:
    """`GET /state` with a keep-alive connection every 50 ms; latencies (ms) to `out`."""
    import http.client

    ms: list[float] = []
    failures = 0
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=30.0)
    headers = {"Authorization": f"Bearer {token}"}
    out.send("reading")
    while not stop.wait(0.05):
        sent = time.monotonic()
        try:
            connection.request("GET", "/api/v1/state", headers=headers)
            response = connection.getresponse()
            response.read()
            ok = response.status == 200
        except (OSError, http.client.HTTPException):
            ok = False
            connection.close()
            connection = http.client.HTTPConnection("127.0.0.1", port, timeout=30.0)
        if ok:
            ms.append((time.monotonic() - sent) * 1e3)
        else:
            failures += 1
    out.send((ms, failures))


class StateReads:
    """A signed-in operator's `GET /state` every 50 ms, from a process of its own (a
    client on another machine does not share the bench's interpreter): latencies (ms)."""

    def __init__(self, port: int, token: str) -> None:
        import multiprocessing

        context = multiprocessing.get_context("spawn")
        self._stop = context.Event()
        self._out, child = context.Pipe(duplex=False)
        self._process = context.Process(
            target=_read_states, args=(port, token, self._stop, child), daemon=True
        )
        self._process.start()
        self.ms: list[float] = []
        self.failures = 0
        self._out.poll(60.0)  # reading: the stops begin only once it reads
        self._out.recv()

    def close(self) -> None:
        time.sleep(0.2)  # at least a few reads, however short the scenario
        self._stop.set()
        if self._out.poll(30.0):
            self.ms, self.failures = self._out.recv()
        self._process.join(timeout=10.0)


class Watcher:
    """A `GET /state/stream` reader at every tick: when it saw each latched state."""

    def __init__(self, url: str, token: str) -> None:
        self._latched: list[float] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(url, token), daemon=True)
        self._thread.start()

    def _run(self, url: str, token: str) -> None:
        while not self._stop.is_set():
            try:
                with (
                    httpx.Client(base_url=url, timeout=30.0, headers=bearer(token)) as http,
                    http.stream("GET", "/api/v1/state/stream", params={"rate_hz": 50}) as events,
                ):
                    for line in events.iter_lines():
                        if self._stop.is_set():
                            return
                        if line.startswith("data:") and '"estop":true' in line:
                            with self._lock:
                                self._latched.append(time.monotonic())
            except httpx.HTTPError:
                time.sleep(0.1)

    def seen_after(self, sent: float, timeout_s: float = 5.0) -> float | None:
        """Milliseconds from `sent` to the first latched state seen after it."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._lock:
                seen = [t for t in self._latched if t >= sent]
            if seen:
                return (seen[0] - sent) * 1e3
            time.sleep(0.002)
        return None

    def close(self) -> None:
        self._stop.set()


# ---------------------------------------------------------------------- the stops


def _until(serve: Serve, predicate: Any, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            if predicate(serve.state()):
                return True
        except (httpx.HTTPError, ValueError):
            pass
        time.sleep(0.05)
    return False


def _prepare(serve: Serve, moving: bool, sign: float) -> None:
    """The latched stop reset at rest; the arm set moving (teleop) where asked."""
    http = serve.http
    _until(serve, lambda s: s["at_rest"], 60.0)
    http.post("/api/v1/reset").raise_for_status()
    if moving:
        http.put("/api/v1/mode", json={"mode": "teleop"}).raise_for_status()
        angles = {"mast_roll": 90.0 * sign}
        http.put("/api/v1/joints", json={"angles_deg": angles}).raise_for_status()


def stops(serve: Serve, count_: int, *, moving: bool, watcher: Watcher, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    answer, latched, seen = [], [], []
    unanswered = not_latched = 0
    for i in range(count_):
        _prepare(serve, moving, 1.0 if i % 2 == 0 else -1.0)
        time.sleep(float(rng.uniform(0.2, 0.5) if moving else rng.uniform(0.02, 0.1)))
        # A new connection for each stop (a button box, a script): made before the clock
        # starts, connected after it.
        connection = http.client.HTTPConnection("127.0.0.1", serve.port, timeout=30.0)
        sent = time.monotonic()
        try:
            connection.request("POST", "/api/v1/estop", headers={"Content-Length": "0"})
            response = connection.getresponse()
            data = response.read()
        except OSError:
            unanswered += 1
            continue
        finally:
            connection.close()
        answer.append((time.monotonic() - sent) * 1e3)
        body = json.loads(data)
        if body.get("estop"):
            latched.append((float(body["time_s"]) - sent) * 1e3)
        else:
            not_latched += 1
        shown = watcher.seen_after(sent)
        if shown is not None:
            seen.append(shown)
    return {
        "answer_ms": spread(answer),
        "latched_ms": spread(latched),
        "seen_ms": spread(seen),
        "unanswered": unanswered,
        "answers_without_the_stop": not_latched,
    }


def _goals(result: dict[str, Any]) -> dict[str, bool]:
    def p99(key: str) -> float:
        value = result[key]["p99"]
        return math.inf if value is None else float(value)

    return {
        "answer_p99": p99("answer_ms") <= GOALS["answer_p99_ms"],
        "latched_p99": p99("latched_ms") <= GOALS["latched_p99_ms"],
        "state_p99": p99("state_ms") <= GOALS["state_p99_ms"],
        "tick_period_p99": p99("tick_period_ms") <= GOALS["tick_period_p99_ms"],
        "no_missed_tick": result["missed_ticks"] == GOALS["missed_ticks"],
        "no_link_lost_stop": result["link_lost_stops"] == 0,
    }


def run_scenario(name: str, stops_: int, seed: int, neighbour: bool) -> dict[str, Any]:
    serve = Serve(ui=True)
    try:
        result: dict[str, Any] = {"ready_s": round(serve.wait_ready(), 2)}
        token = serve.sign_in()
        serve.add_user("ana", "operator", "correct horse battery")
        operator = serve.token("op", "operator")
        with Neighbour(1 if neighbour else 0):
            loads = Loads(loads_of(name, serve, token))
            time.sleep(3.0)  # the loads under way
            reads = StateReads(serve.port, operator)
            watcher = Watcher(serve.url, token)
            since = serve.state()["tick"]
            try:
                result.update(stops(serve, stops_, moving=name in MOVING, watcher=watcher,
                                    seed=seed))  # fmt: skip
            finally:
                reads.close()
                watcher.close()
                result["load_per_s"] = loads.close()
        timing = serve.http.get(
            "/api/v1/controller/timing", params={"since_tick": since, "samples": True}
        ).json()
        result["state_ms"] = spread(reads.ms)
        result["state_failures"] = reads.failures
        result["tick_period_ms"] = spread(timing["periods_ms"])
        result["tick_duration_ms"] = spread(timing["durations_ms"])
        result["late_ticks"] = timing["late_ticks"]
        result["missed_ticks"] = timing["missed_ticks"]
        result["ticks"] = timing["ticks"]
        log = serve.log_tail()
        result["link_lost_stops"] = log.count("link lost")
        result["controller_losses"] = log.count("controller lost")
        result["goals_met"] = _goals(result)
        return result
    finally:
        serve.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--stops", type=int, default=100, help="e-stops per scenario")
    parser.add_argument("--scenarios", default=",".join(SCENARIOS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--no-neighbour", action="store_true", help="without the CPU-bound neighbour"
    )
    parser.add_argument("--out", type=Path, help="also write the JSON here")
    args = parser.parse_args()
    names = [n for n in args.scenarios.split(",") if n]
    unknown = sorted(set(names) - set(SCENARIOS))
    if unknown:
        raise SystemExit(f"unknown scenarios {unknown}; choose from {', '.join(SCENARIOS)}")
    results = {}
    for name in names:
        results[name] = run_scenario(name, args.stops, args.seed, not args.no_neighbour)
        print(f"bench/abuse.py: {name}: {json.dumps(results[name])}", file=__import__("sys").stderr)
    report = {
        "benchmark": "abuse",
        "machine": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "load_1min": round(os.getloadavg()[0], 2),
        },
        "neighbour": not args.no_neighbour,
        "stops_per_scenario": args.stops,
        "goals": GOALS,
        "scenarios": results,
        "all_goals_met": all(all(r["goals_met"].values()) for r in results.values()),
    }
    text = json.dumps(report, indent=2)
    print(text)
    if args.out is not None:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    os.chdir(REPO)
    main()
