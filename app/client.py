"""A typed Python client of the station's REST API (on httpx), for scripts and machines.

    from app.client import StationClient, StationProblemError
    with StationClient("http://127.0.0.1:8080", token=TOKEN) as station:
        station.set_mode("robotic")
        state = station.set_target(25.0, 0.0, 12.0)        # the first state after it
        for state in station.stream(rate_hz=5):           # server-sent events
            if state.at_rest:
                break
        job = station.start_training("coarse", spacing_ft=3)
        job = station.wait_for_job(job.id)                 # follows its events to the end
        newest = station.recordings().files[-1]            # the flight recorder's files
        station.download_recording(newest.name, "incident.mcap")

Every route has a method; answers are the API's own response models
(`app.api.schemas.responses`: `StateOut`, `TrainingJobOut`...; frozen pydantic models in
feet and degrees, exactly what `/openapi.json` describes), so a type checker sees every
field and a station that answers off-contract raises `pydantic.ValidationError`. A problem
answer (RFC 9457) raises `StationProblemError` with its status, type, title and detail (and
`nearest_ft`, `errors`... in `extra`). The token is a bearer token from
`emma users token NAME`; the e-stop and health need none.
"""

from __future__ import annotations

import contextlib
import math
import threading
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any, TypeVar
from urllib.parse import quote

import httpx
from pydantic import BaseModel

from app.api.schemas.responses import (
    ActiveTableOut,
    AuditListOut,
    AuditRecordOut,
    BoxOut,
    CylinderOut,
    HealthOut,
    IKOut,
    MeOut,
    PlanOut,
    RecordingListOut,
    RobotOut,
    StateOut,
    SweepOut,
    TableDetailOut,
    TableOut,
    TimingOut,
    TrainingJobListOut,
    TrainingJobOut,
    WorldChangeOut,
    WorldOut,
)

API = "/api/v1"
_Model = TypeVar("_Model", bound=BaseModel)


class StationProblemError(Exception):
    """A problem answer of the station: status (HTTP), type (`urn:emma:problem:...`),
    title, detail, and any extension members in `extra`."""

    def __init__(self, status: int, problem: Mapping[str, Any]) -> None:
        self.status = status
        self.type = str(problem.get("type", "about:blank"))
        self.title = str(problem.get("title", ""))
        self.detail = str(problem.get("detail", ""))
        self.extra = {
            k: v for k, v in problem.items() if k not in ("type", "title", "detail", "status")
        }
        super().__init__(f"{status} {self.title}: {self.detail}")

    @property
    def slug(self) -> str:
        """The last part of `type`, e.g. "out-of-workspace"."""
        return self.type.rsplit(":", 1)[-1]


class Jog:
    """A servo command held by `StationClient.jog`: `set` changes it, `last` is the state
    the latest command answered with, `error` the refusal that stopped the holding."""

    def __init__(
        self,
        client: StationClient,
        velocity_ft_s: Sequence[float],
        frame: str,
        gripper_deg_s: float,
    ) -> None:
        self._client = client
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self.velocity_ft_s = tuple(float(v) for v in velocity_ft_s)
        self.frame = frame
        self.gripper_deg_s = float(gripper_deg_s)
        self.last: StateOut | None = None
        self.error: StationProblemError | None = None

    def set(
        self,
        velocity_ft_s: Sequence[float],
        *,
        frame: str | None = None,
        gripper_deg_s: float | None = None,
    ) -> None:
        """Hold another command from now on (sent at once)."""
        with self._lock:
            self.velocity_ft_s = tuple(float(v) for v in velocity_ft_s)
            self.frame = frame or self.frame
            if gripper_deg_s is not None:
                self.gripper_deg_s = float(gripper_deg_s)
        self.send()

    def send(self) -> None:
        with self._lock:
            velocity, frame, gripper = self.velocity_ft_s, self.frame, self.gripper_deg_s
        try:
            self.last = self._client.servo(velocity, frame=frame, gripper_deg_s=gripper)
        except StationProblemError as error:
            self.error = error
            self._stop.set()
            raise

    def _hold(self, period_s: float) -> None:
        while not self._stop.wait(period_s):
            try:
                self.send()
            except StationProblemError:
                return


class StationClient:
    """The station at `base_url` (`http(s)://host:port`), as user `token` (or nobody).

    verify: httpx's TLS verification (a path to a CA bundle, an SSL context, or True).
    timeout_s: per request.
    """

    def __init__(
        self,
        base_url: str,
        *,
        token: str | None = None,
        verify: Any = True,
        timeout_s: float = 30.0,
    ) -> None:
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self.http = httpx.Client(
            base_url=base_url.rstrip("/"), headers=headers, verify=verify, timeout=timeout_s
        )

    def close(self) -> None:
        self.http.close()

    def __enter__(self) -> StationClient:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        self.close()

    # ------------------------------------------------------------------ plumbing

    def _call(self, method: str, path: str, body: Any = None, **params: Any) -> Any:
        """The JSON of the answer to `method path`; StationProblemError for a problem."""
        response = self.http.request(
            method,
            API + path,
            json=body,
            params={k: v for k, v in params.items() if v is not None} or None,
        )
        return _answer(response)

    def _as(
        self, model: type[_Model], method: str, path: str, body: Any = None, **params: Any
    ) -> _Model:
        return model.model_validate(self._call(method, path, body, **params))

    def _events(self, path: str, model: type[_Model], **params: Any) -> Iterator[_Model]:
        """Each server-sent event of `path` as `model`, until the station ends the stream."""
        with self.http.stream("GET", API + path, params=params or None, timeout=None) as response:
            if response.status_code != 200:
                response.read()
                _answer(response)
            for data in _sse_data(response.iter_lines()):
                yield model.model_validate_json(data)

    # ------------------------------------------------------------------ the station

    def health(self) -> HealthOut:
        return self._as(HealthOut, "GET", "/health")

    def me(self) -> MeOut:
        return self._as(MeOut, "GET", "/me")

    def robot(self) -> RobotOut:
        return self._as(RobotOut, "GET", "/robot")

    def state(self) -> StateOut:
        return self._as(StateOut, "GET", "/state")

    def timing(self, since_tick: int = 0, *, samples: bool = False) -> TimingOut:
        return self._as(
            TimingOut, "GET", "/controller/timing", since_tick=since_tick, samples=samples
        )

    def stream(self, *, rate_hz: float = 10.0) -> Iterator[StateOut]:
        """States as the station publishes them (server-sent events), at most `rate_hz`
        a second; stops when the station closes the stream or the caller stops iterating."""
        return self._events("/state/stream", StateOut, rate_hz=rate_hz)

    # ------------------------------------------------------------------ commands

    def set_mode(self, mode: str) -> StateOut:
        return self._as(StateOut, "PUT", "/mode", {"mode": mode})

    def set_target(self, x_ft: float, y_ft: float, z_ft: float) -> StateOut:
        return self._as(StateOut, "PUT", "/target", {"x_ft": x_ft, "y_ft": y_ft, "z_ft": z_ft})

    def set_joints(self, angles_deg: Mapping[str, float]) -> StateOut:
        return self._as(StateOut, "PUT", "/joints", {"angles_deg": dict(angles_deg)})

    def set_speed(self, speed_scale: float) -> StateOut:
        return self._as(StateOut, "PUT", "/speed", {"speed_scale": speed_scale})

    def estop(self) -> StateOut:
        return self._as(StateOut, "POST", "/estop")

    def servo(
        self,
        velocity_ft_s: Sequence[float],
        *,
        frame: str = "tank",
        gripper_deg_s: float = 0.0,
    ) -> StateOut:
        """One servo command (robotic mode): the TCP's velocity for the next 0.2 s. To
        hold it, send it again within that (or use `jog`); zeros let go."""
        body = {
            "velocity_ft_s": [float(v) for v in velocity_ft_s],
            "frame": frame,
            "gripper_deg_s": float(gripper_deg_s),
        }
        return self._as(StateOut, "POST", "/servo", body)

    @contextlib.contextmanager
    def jog(
        self,
        velocity_ft_s: Sequence[float],
        *,
        frame: str = "tank",
        gripper_deg_s: float = 0.0,
        period_s: float = 0.05,
    ) -> Iterator[Jog]:
        """Hold a servo command while the `with` block runs: it is sent every `period_s`
        (well inside the station's 0.2-s dead-man) from a thread of its own, and let go
        (zeros) when the block ends, also on an exception. A refused command stops the
        holding and is raised when the block ends (`StationProblemError`).

            with client.jog((0.0, 0.0, 0.25)) as jog:   # up at 0.25 ft/s
                time.sleep(2.0)
                jog.set((0.25, 0.0, 0.0))               # then along x
                time.sleep(1.0)
            print(jog.last.servo.travelled_ft)
        """
        if not (math.isfinite(period_s) and 0.0 < period_s <= 0.15):
            raise ValueError(
                f"period_s must be > 0 and <= 0.15 (the dead-man is 0.2 s); got {period_s}"
            )
        held = Jog(self, velocity_ft_s, frame, gripper_deg_s)
        thread = threading.Thread(target=held._hold, args=(period_s,), name="emma-jog", daemon=True)
        held.send()
        thread.start()
        try:
            yield held
        finally:
            held._stop.set()
            thread.join()
            held.last = self.servo((0.0, 0.0, 0.0), frame=held.frame)
        if held.error is not None:
            raise held.error

    def hold_twist(
        self,
        velocity_ft_s: Sequence[float],
        seconds: float,
        *,
        frame: str = "tank",
        gripper_deg_s: float = 0.0,
    ) -> StateOut:
        """Hold a servo command for `seconds`, then let go; the state after letting go."""
        with self.jog(velocity_ft_s, frame=frame, gripper_deg_s=gripper_deg_s) as held:
            held._stop.wait(seconds)
        assert held.last is not None
        return held.last

    def reset(self) -> StateOut:
        return self._as(StateOut, "POST", "/reset")

    # ------------------------------------------------------------------ queries

    def ik(
        self,
        points_ft: Sequence[Sequence[float]],
        *,
        refine: bool = True,
        include_raw: bool = False,
    ) -> IKOut:
        body = {
            "points_ft": [list(p) for p in points_ft],
            "refine": refine,
            "include_raw": include_raw,
        }
        return self._as(IKOut, "POST", "/ik", body)

    def plan(self, x_ft: float, y_ft: float, z_ft: float) -> PlanOut:
        return self._as(PlanOut, "POST", "/plan", {"x_ft": x_ft, "y_ft": y_ft, "z_ft": z_ft})

    # ------------------------------------------------------------------ tables

    def tables(self) -> list[TableOut]:
        return [TableOut.model_validate(t) for t in self._call("GET", "/tables")]

    def table(self, name: str) -> TableDetailOut:
        return self._as(TableDetailOut, "GET", f"/tables/{name}")

    def table_plot(self, name: str) -> bytes:
        response = self.http.get(f"{API}/tables/{name}/plot.png")
        if response.status_code != 200:
            _answer(response)
        return response.content

    def active_table(self) -> ActiveTableOut:
        return self._as(ActiveTableOut, "GET", "/controller/table")

    def activate_table(self, name: str) -> ActiveTableOut:
        return self._as(ActiveTableOut, "PUT", "/controller/table", {"name": name})

    # ------------------------------------------------------------------ the world

    def world(self) -> WorldOut:
        return self._as(WorldOut, "GET", "/world")

    def world_object(self, name: str) -> CylinderOut | BoxOut:
        found = self._call("GET", f"/world/objects/{name}")
        return (BoxOut if found["kind"] == "box" else CylinderOut).model_validate(found)

    def put_object(self, name: str, shape: Mapping[str, Any]) -> WorldChangeOut:
        """Add, move or resize object `name`: `shape` is {"kind": "cylinder", "start_ft",
        "end_ft", "radius_ft"} or {"kind": "box", "center_ft", "size_ft", "yaw_deg"}."""
        return self._as(WorldChangeOut, "PUT", f"/world/objects/{name}", dict(shape))

    def delete_object(self, name: str) -> WorldChangeOut:
        return self._as(WorldChangeOut, "DELETE", f"/world/objects/{name}")

    def plan_sweep(
        self,
        region_ft: tuple[float, float, float, float],
        *,
        spacing_ft: float = 1.0,
        standoff_ft: float = 1.0,
    ) -> SweepOut:
        """Plan a sweep over the floor rectangle (x_min, x_max, y_min, y_max) ft."""
        body = _sweep_body(region_ft, spacing_ft, standoff_ft)
        return self._as(SweepOut, "POST", "/tasks/sweep", body)

    def start_sweep(
        self,
        region_ft: tuple[float, float, float, float],
        *,
        spacing_ft: float = 1.0,
        standoff_ft: float = 1.0,
    ) -> StateOut:
        """Plan a sweep and run it (robotic mode); the state's `task` follows it."""
        return self._as(
            StateOut, "POST", "/tasks/sweep/start", _sweep_body(region_ft, spacing_ft, standoff_ft)
        )

    def pause_task(self) -> StateOut:
        return self._as(StateOut, "POST", "/tasks/current/pause")

    def resume_task(self) -> StateOut:
        return self._as(StateOut, "POST", "/tasks/current/resume")

    def cancel_task(self) -> StateOut:
        return self._as(StateOut, "POST", "/tasks/current/cancel")

    # ------------------------------------------------------------------ training

    def start_training(
        self,
        name: str,
        *,
        spacing_ft: float = 1.0,
        grid: Mapping[str, Any] | None = None,
        profile: str = "default",
        seed: int = 0,
        settings: Mapping[str, Any] | None = None,
        from_table: str | None = None,
    ) -> TrainingJobOut:
        """A training job; with `from_table`, that volume table retrained incrementally for
        the world the station runs (its grid; `grid` and `spacing_ft` unused)."""
        body = {
            "name": name,
            "grid": dict(grid) if grid is not None else {"kind": "plane", "spacing_ft": spacing_ft},
            "profile": profile,
            "seed": seed,
            "settings": dict(settings or {}),
            "from_table": from_table,
        }
        return self._as(TrainingJobOut, "POST", "/training-jobs", body)

    def jobs(self, *, status: str | None = None, limit: int = 100) -> list[TrainingJobOut]:
        found = self._as(TrainingJobListOut, "GET", "/training-jobs", status=status, limit=limit)
        return list(found.jobs)

    def job(self, job_id: str) -> TrainingJobOut:
        return self._as(TrainingJobOut, "GET", f"/training-jobs/{job_id}")

    def cancel_job(self, job_id: str) -> TrainingJobOut:
        return self._as(TrainingJobOut, "POST", f"/training-jobs/{job_id}/cancel")

    def job_events(self, job_id: str) -> Iterator[TrainingJobOut]:
        """The job at each change (server-sent events) until it finishes."""
        return self._events(f"/training-jobs/{job_id}/events", TrainingJobOut)

    def wait_for_job(self, job_id: str) -> TrainingJobOut:
        """Follow a job's events to its end; the finished job."""
        last = self.job(job_id)
        for event in self.job_events(job_id):
            last = event
        return last

    # ------------------------------------------------------------------ the audit trail

    def audit(
        self,
        *,
        since: str | None = None,
        until: str | None = None,
        user: str | None = None,
        kind: str | None = None,
        limit: int = 100,
    ) -> list[AuditRecordOut]:
        found = self._as(
            AuditListOut,
            "GET",
            "/audit",
            since=since,
            until=until,
            user=user,
            kind=kind,
            limit=limit,
        )
        return list(found.records)

    # ------------------------------------------------------------------ recordings

    def recordings(self) -> RecordingListOut:
        """The flight recordings, oldest first, with the folder's total and cap (engineer)."""
        return self._as(RecordingListOut, "GET", "/recordings")

    def download_recording(self, name: str, out_path: str | Path) -> Path:
        """Recording `name` (as `recordings()` names it) streamed into the new file
        `out_path` (FileExistsError if it exists: never overwritten); its path. The file
        being written comes as far as it was written; a download cut off leaves no file."""
        out = Path(out_path)
        with self.http.stream("GET", f"{API}/recordings/{quote(name, safe='')}") as response:
            if response.status_code != 200:
                response.read()
                _answer(response)
            with open(out, "xb") as file:
                try:
                    for chunk in response.iter_bytes():
                        file.write(chunk)
                except BaseException:
                    file.close()
                    out.unlink()
                    raise
        return out


def _sweep_body(
    region_ft: tuple[float, float, float, float], spacing_ft: float, standoff_ft: float
) -> dict[str, Any]:
    keys = ("x_min_ft", "x_max_ft", "y_min_ft", "y_max_ft")
    region = dict(zip(keys, region_ft, strict=True))
    return {"region": region, "spacing_ft": spacing_ft, "standoff_ft": standoff_ft}


def _answer(response: httpx.Response) -> Any:
    """The JSON of a good answer; `StationProblemError` for a problem (or any error)."""
    if response.status_code < 400:
        return response.json() if response.content else None
    try:
        problem = response.json()
    except ValueError:
        problem = {"title": response.reason_phrase, "detail": response.text[:500]}
    if not isinstance(problem, dict):
        problem = {"title": response.reason_phrase, "detail": str(problem)[:500]}
    raise StationProblemError(response.status_code, problem)


def _sse_data(lines: Iterator[str]) -> Iterator[str]:
    """The `data` of each server-sent event (multi-line data joined)."""
    data: list[str] = []
    for line in lines:
        if not line:
            if data:
                yield "\n".join(data)
                data = []
        elif line.startswith("data:"):
            data.append(line[5:].lstrip(" "))
    if data:
        yield "\n".join(data)


__all__ = ["StationClient", "StationProblemError"]
