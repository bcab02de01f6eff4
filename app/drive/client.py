"""The `opcua` drive: the station as an OPC UA client of the arm's drive controller.

`OpcUaDrive` runs the link in a thread of its own (an asyncio loop, asyncua's client), so
the tick never waits for the network: `exchange` queues the tick's setpoint and returns
the newest feedback that has come back. Each setpoint goes out as one Write of the
setpoint block (`app.drive.nodes.SETPOINTS`, its Sequence last) followed at once by one
Read of the feedback block; both are pipelined (a setpoint does not wait for the previous
one's answer), at most `max_in_flight` at a time. The round trip is the time from a
setpoint's Write to the Read that follows it. A broken connection, an error answer or too
many setpoints unanswered take the link down (`link()` says why); it is made again every
`retry_s`, and the first thing read on a new connection is the feedback (the controller
resynchronises from it: `emma.control.tick`).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import threading
import time
from collections import deque
from typing import Any

import numpy as np
from asyncua import Client, ua

from app.drive.certificates import application_uri
from app.drive.config import DriveAddressError, DriveConfig
from app.drive.nodes import FEEDBACK, NAMESPACE, SETPOINTS
from emma.drive.link import Feedback, Setpoint

log = logging.getLogger("emma.drive")

_D = ua.VariantType.Double
_B = ua.VariantType.Boolean
_U = ua.VariantType.UInt32


class OpcUaDrive:
    """The drive controller of `config` (checked by `app.drive.config.drive_config`) over
    OPC UA (see the module's docstring)."""

    kind = "opcua"

    def __init__(
        self,
        config: DriveConfig,
        *,
        timeout_s: float = 2.0,
        retry_s: float = 0.5,
        max_in_flight: int = 8,
    ) -> None:
        if config.kind != "opcua":
            raise DriveAddressError(f"not an OPC UA drive address: {config.url!r}")
        self.url = config.url
        self._config = config
        self._timeout_s = timeout_s
        self._retry_s = retry_s
        self._max_in_flight = max_in_flight
        self._latest: Feedback | None = None
        self._down: str | None = "not connected yet"
        self._pending: deque[Setpoint] = deque(maxlen=64)
        self._loop = asyncio.new_event_loop()
        self._wake: asyncio.Event | None = None
        self._closed = False
        self._connected = threading.Event()
        self.round_trips: deque[float] = deque(maxlen=512)
        """The last round trips (s), for the bench and the state."""
        logging.getLogger("asyncua").setLevel(logging.ERROR)  # the link's own words say it
        self._thread = threading.Thread(target=self._run, name="emma-drive-link", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ the tick's side

    def reset(self, q: np.ndarray) -> None:
        """Nothing: a real arm is where it is (the controller starts from its feedback)."""

    def exchange(self, setpoint: Setpoint, dt: float) -> Feedback | None:
        self._pending.append(setpoint)
        wake = self._wake
        if wake is not None and not self._closed:
            with contextlib.suppress(RuntimeError):
                self._loop.call_soon_threadsafe(wake.set)
        return self._latest

    def link(self) -> str | None:
        return self._down

    def wait_connected(self, timeout_s: float) -> Feedback | None:
        """The first feedback of a connection, waited for up to `timeout_s` (None if none)."""
        self._connected.wait(timeout_s)
        return self._latest

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        wake = self._wake
        if wake is not None:
            with contextlib.suppress(RuntimeError):
                self._loop.call_soon_threadsafe(wake.set)
        self._thread.join(timeout=5.0)

    # ------------------------------------------------------------------ the link's thread

    def _run(self) -> None:
        asyncio.set_event_loop(self._loop)
        try:
            self._loop.run_until_complete(self._main())
        finally:
            self._loop.close()

    async def _main(self) -> None:
        self._wake = asyncio.Event()
        while not self._closed:
            try:
                await self._session()
            except Exception as error:  # every failure of the link is a reason, shown
                why = _why(error)
                if self._down is None or self._down == "not connected yet":
                    log.error("the drive link is down: %s", why)
                self._down = why
            self._connected.clear()
            if not self._closed:
                await asyncio.sleep(self._retry_s)

    async def _session(self) -> None:
        client = Client(self.url, timeout=self._timeout_s)
        client.session_timeout = 10_000
        s = self._config
        if s.certificate is not None:
            uri = application_uri(s.certificate)
            if uri is not None:  # the URI the drive controller checks against the certificate
                client.application_uri = uri
            await client.set_security(
                _basic256sha256(),
                str(s.certificate),
                str(s.private_key),
                server_certificate=str(s.server_certificate),
                mode=ua.MessageSecurityMode.SignAndEncrypt,
            )
            if s.user is not None:
                client.set_user(s.user)
                client.set_password(s.password or "")
        failed: asyncio.Future[None] = asyncio.get_running_loop().create_future()
        async with client:
            idx = await client.get_namespace_index(NAMESPACE)
            write = [client.get_node(ua.NodeId(spec.id, idx)) for spec in SETPOINTS]  # type: ignore[arg-type]
            read = [client.get_node(ua.NodeId(spec.id, idx)) for spec in FEEDBACK]  # type: ignore[arg-type]
            self._latest = _feedback(await client.read_values(read), None)
            self._pending.clear()
            self._down = None
            self._connected.set()
            log.info("drive link up: %s", self.url)
            in_flight: set[asyncio.Task[None]] = set()
            try:
                await self._exchanges(client, write, read, in_flight, failed)
            finally:
                for task in in_flight:
                    task.cancel()
                for future in (failed, *in_flight):
                    if future.done() and not future.cancelled():
                        future.exception()  # retrieved: the session's failure says it

    async def _exchanges(
        self,
        client: Client,
        write: list[Any],
        read: list[Any],
        in_flight: set[asyncio.Task[None]],
        failed: asyncio.Future[None],
    ) -> None:
        """Every setpoint the tick queues, sent as it comes, until the link fails."""
        assert self._wake is not None
        while not self._closed:
            waiter: asyncio.Future[Any] = asyncio.ensure_future(self._wake.wait())
            done, _ = await asyncio.wait({waiter, failed}, return_when=asyncio.FIRST_COMPLETED)
            waiter.cancel()
            if failed in done:
                failed.result()  # raises the failure
            self._wake.clear()
            while self._pending:
                setpoint = self._pending.popleft()
                if len(in_flight) >= self._max_in_flight:
                    raise ConnectionError(
                        f"{len(in_flight)} setpoints unanswered: the drive controller "
                        "does not keep up"
                    )
                task = asyncio.ensure_future(self._one(client, write, read, setpoint))
                in_flight.add(task)
                task.add_done_callback(lambda t: _settle(t, in_flight, failed))

    async def _one(
        self, client: Client, write: list[Any], read: list[Any], setpoint: Setpoint
    ) -> None:
        values = [
            ua.Variant(np.degrees(setpoint.q).tolist(), _D),
            ua.Variant(np.degrees(setpoint.dq).tolist(), _D),
            ua.Variant(bool(setpoint.enable), _B),
            ua.Variant(bool(setpoint.estop), _B),
            ua.Variant(int(setpoint.seq) % 2**32, _U),
        ]
        sent = time.perf_counter()
        written = asyncio.ensure_future(client.write_values(write, values))
        answered = asyncio.ensure_future(client.read_values(read))
        for request in (written, answered):
            request.add_done_callback(_retrieved)
        await asyncio.wait((written, answered))
        for request in (written, answered):
            error = request.exception()
            if error is not None:
                raise error
        raw = answered.result()
        round_trip = time.perf_counter() - sent
        self.round_trips.append(round_trip)
        feedback = _feedback(raw, round_trip)
        latest = self._latest
        if (
            latest is None
            or feedback.counter != latest.counter
            or feedback.seq_echo != latest.seq_echo
        ):
            self._latest = feedback


def _settle(
    task: asyncio.Task[None], in_flight: set[asyncio.Task[None]], failed: asyncio.Future[None]
) -> None:
    in_flight.discard(task)
    if task.cancelled():
        return
    error = task.exception()
    if error is not None and not failed.done():
        failed.set_exception(error)


def _retrieved(future: asyncio.Future[Any]) -> None:
    """A request's failure is the session's (said once, by it), not an asyncio warning."""
    if not future.cancelled():
        future.exception()


def _feedback(values: list[Any], round_trip: float | None) -> Feedback:
    angles, velocities, status, fault, counter, clock, echo, gaps, enabled, brakes, why = values
    q = np.radians(np.asarray(angles, dtype=float))
    if q.shape != (20,):
        raise ConnectionError(f"the drive controller sent {q.size} angles, not 20")
    return Feedback(
        q=q,
        dq=np.radians(np.asarray(velocities, dtype=float)),
        status=np.asarray(status, dtype=np.uint16),
        fault=np.asarray(fault, dtype=np.uint16),
        counter=int(counter),
        clock_s=float(clock),
        seq_echo=int(echo),
        gaps=int(gaps),
        enabled=bool(enabled),
        brakes=bool(brakes),
        stopped_why=str(why or ""),
        round_trip_s=round_trip,
    )


def _basic256sha256() -> Any:
    from asyncua.crypto.security_policies import SecurityPolicyBasic256Sha256

    return SecurityPolicyBasic256Sha256


def _why(error: BaseException) -> str:
    if isinstance(error, (asyncio.TimeoutError, TimeoutError)):
        return "the drive controller did not answer in time"
    if isinstance(error, ConnectionRefusedError):
        return "the drive controller refused the connection (is it running?)"
    if isinstance(error, ua.UaStatusCodeError):
        return f"the drive controller answered {type(error).__name__}"
    text = str(error) or type(error).__name__
    return f"connection to the drive controller failed: {text}"


__all__ = ["OpcUaDrive"]
