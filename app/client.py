"""A typed Python client of the station's REST API (on httpx), for scripts and machines.

    from app.client import StationClient, StationProblemError
    with StationClient("http://127.0.0.1:8080", token=TOKEN) as station:
        station.set_mode("robotic")
        state = station.set_target(25.0, 0.0, 12.0)        # the first state after it
        for state in station.stream(rate_hz=5):           # server-sent events
            if state["at_rest"]:
                break
        job = station.start_training("coarse", spacing_ft=3)
        job = station.wait_for_job(job["id"])              # follows its events to the end

Every route has a method; answers are the API's JSON (dicts, feet and degrees). A problem
answer (RFC 9457) raises `StationProblemError` with its status, type, title and detail (and
`nearest_ft`, `errors`... in `extra`). The token is a bearer token from
`emma users token NAME`; the e-stop and health need none.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Mapping, Sequence
from types import TracebackType
from typing import Any

import httpx

API = "/api/v1"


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
        response = self.http.request(
            method,
            API + path,
            json=body,
            params={k: v for k, v in params.items() if v is not None} or None,
        )
        return _answer(response)

    # ------------------------------------------------------------------ the station

    def health(self) -> dict[str, Any]:
        return dict(self._call("GET", "/health"))

    def me(self) -> dict[str, Any]:
        return dict(self._call("GET", "/me"))

    def robot(self) -> dict[str, Any]:
        return dict(self._call("GET", "/robot"))

    def state(self) -> dict[str, Any]:
        return dict(self._call("GET", "/state"))

    def timing(self, since_tick: int = 0, *, samples: bool = False) -> dict[str, Any]:
        return dict(self._call("GET", "/controller/timing", since_tick=since_tick, samples=samples))

    def stream(self, *, rate_hz: float = 10.0) -> Iterator[dict[str, Any]]:
        """States as the station publishes them (server-sent events), at most `rate_hz`
        a second; stops when the station closes the stream or the caller stops iterating."""
        with self.http.stream(
            "GET", f"{API}/state/stream", params={"rate_hz": rate_hz}, timeout=None
        ) as response:
            if response.status_code != 200:
                response.read()
                _answer(response)
            for data in _sse_data(response.iter_lines()):
                yield dict(json.loads(data))

    # ------------------------------------------------------------------ commands

    def set_mode(self, mode: str) -> dict[str, Any]:
        return dict(self._call("PUT", "/mode", {"mode": mode}))

    def set_target(self, x_ft: float, y_ft: float, z_ft: float) -> dict[str, Any]:
        return dict(self._call("PUT", "/target", {"x_ft": x_ft, "y_ft": y_ft, "z_ft": z_ft}))

    def set_joints(self, angles_deg: Mapping[str, float]) -> dict[str, Any]:
        return dict(self._call("PUT", "/joints", {"angles_deg": dict(angles_deg)}))

    def set_speed(self, speed_scale: float) -> dict[str, Any]:
        return dict(self._call("PUT", "/speed", {"speed_scale": speed_scale}))

    def estop(self) -> dict[str, Any]:
        return dict(self._call("POST", "/estop"))

    def reset(self) -> dict[str, Any]:
        return dict(self._call("POST", "/reset"))

    # ------------------------------------------------------------------ queries

    def ik(
        self,
        points_ft: Sequence[Sequence[float]],
        *,
        refine: bool = True,
        include_raw: bool = False,
    ) -> dict[str, Any]:
        body = {
            "points_ft": [list(p) for p in points_ft],
            "refine": refine,
            "include_raw": include_raw,
        }
        return dict(self._call("POST", "/ik", body))

    def plan(self, x_ft: float, y_ft: float, z_ft: float) -> dict[str, Any]:
        return dict(self._call("POST", "/plan", {"x_ft": x_ft, "y_ft": y_ft, "z_ft": z_ft}))

    # ------------------------------------------------------------------ tables

    def tables(self) -> list[dict[str, Any]]:
        return list(self._call("GET", "/tables"))

    def table(self, name: str) -> dict[str, Any]:
        return dict(self._call("GET", f"/tables/{name}"))

    def table_plot(self, name: str) -> bytes:
        response = self.http.get(f"{API}/tables/{name}/plot.png")
        if response.status_code != 200:
            _answer(response)
        return response.content

    def active_table(self) -> dict[str, Any]:
        return dict(self._call("GET", "/controller/table"))

    def activate_table(self, name: str) -> dict[str, Any]:
        return dict(self._call("PUT", "/controller/table", {"name": name}))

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
    ) -> dict[str, Any]:
        body = {
            "name": name,
            "grid": dict(grid) if grid is not None else {"kind": "plane", "spacing_ft": spacing_ft},
            "profile": profile,
            "seed": seed,
            "settings": dict(settings or {}),
        }
        return dict(self._call("POST", "/training-jobs", body))

    def jobs(self, *, status: str | None = None, limit: int = 100) -> list[dict[str, Any]]:
        return list(self._call("GET", "/training-jobs", status=status, limit=limit)["jobs"])

    def job(self, job_id: str) -> dict[str, Any]:
        return dict(self._call("GET", f"/training-jobs/{job_id}"))

    def cancel_job(self, job_id: str) -> dict[str, Any]:
        return dict(self._call("POST", f"/training-jobs/{job_id}/cancel"))

    def job_events(self, job_id: str) -> Iterator[dict[str, Any]]:
        """The job at each change (server-sent events) until it finishes."""
        with self.http.stream(
            "GET", f"{API}/training-jobs/{job_id}/events", timeout=None
        ) as response:
            if response.status_code != 200:
                response.read()
                _answer(response)
            for data in _sse_data(response.iter_lines()):
                yield dict(json.loads(data))

    def wait_for_job(self, job_id: str) -> dict[str, Any]:
        """Follow a job's events to its end; the finished job."""
        last: dict[str, Any] = self.job(job_id)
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
    ) -> list[dict[str, Any]]:
        found = self._call(
            "GET", "/audit", since=since, until=until, user=user, kind=kind, limit=limit
        )
        return list(found["records"])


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
