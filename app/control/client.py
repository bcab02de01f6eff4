"""The station's side of the controller process: start it, talk to it, watch it.

    controller = ProcessController(model, table=active, data=Path("data"))
    controller.start()                 # spawns the process; it compiles its kernels
    controller.wait_ready(120.0)       # True once it ticks
    controller.set_mode("teleop")      # a `Call` over the pipe, answered with a `Reply`
    controller.estop("REST API")       # a datagram on the e-stop socket: no lock, no wait
    controller.state                   # the latest state from the shared board
    controller.stop()                  # the arm to rest, then the process exits

It implements `ControllerPort`, so the UI and the API use it exactly as they would use
`emma.control.controller.Controller`. Threads here: the reader (replies), the dispatcher (a byte
on the notify pipe per state: read the board, hand the state to subscribers; end of file:
the process is gone), the heartbeat (bumps the board's counter every 0.1 s and notices a
controller that stopped publishing). A lost controller is reported (`health()`, motion
commands answer `ControllerUnavailableError`) and restarted at once, but only into the
stopped mode with the e-stop latched, from where the arm last was.
"""

from __future__ import annotations

import contextlib
import itertools
import logging
import multiprocessing
import os
import pickle
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from app.control.board import StateBoard
from app.control.messages import (
    HEARTBEAT_PERIOD_S,
    Call,
    Cancel,
    ControllerConfig,
    EstopRequest,
    Failed,
    Inspect,
    Ready,
    Reply,
    Report,
    SetTable,
    SetWorld,
    Shutdown,
    Timing,
    estop_address,
)
from app.control.port import ControllerHealth, ControllerStatus
from app.drive.config import DriveConfig
from app.errors import ControllerUnavailableError
from emma.control.controller import ControllerSettings, ControllerState, TickTiming
from emma.control.mailbox import Mailbox
from emma.control.state import ServoAnswer

if TYPE_CHECKING:
    from app.tables import ActiveTable
    from emma.arm.model import Model

log = logging.getLogger(__name__)

CALL_TIMEOUT_S = 10.0
"""A command the controller has not answered in this long is cancelled there..."""
CANCEL_GRACE_S = 2.0
"""...and one whose cancel is not answered either in this long stops the arm (e-stop)."""
HANG_TIMEOUT_S = 1.0
"""A running controller that publishes no state for this long is hung: killed, restarted."""
STARVED_S = 0.5
"""The hang watch woke this much later than its period: it did not watch, it judges nothing."""
START_TIMEOUT_S = 600.0
"""Longest a controller may take to compile its kernels before it counts as lost."""


@dataclass
class _Pending:
    event: threading.Event = field(default_factory=threading.Event)
    reply: Reply | None = None
    why: str = ""


class _Generation:
    """One controller process and the pipes to it (a restart makes a new one)."""

    def __init__(self, config: ControllerConfig, board: StateBoard) -> None:
        from app.control.process import run_controller

        context = multiprocessing.get_context("spawn")
        self.conn, child_conn = context.Pipe(duplex=True)
        self.notify, child_notify = context.Pipe(duplex=False)
        self.process = context.Process(
            target=run_controller,
            args=(config, child_conn, child_notify, board.memory),
            name="emma-controller",
            # Not a daemon: it has a child of its own (the planner), and a web tier that
            # exits waits for it to bring the arm to rest instead of killing it mid-motion.
            daemon=False,
        )
        self.send_lock = threading.Lock()
        self.pending: dict[int, _Pending] = {}
        self.pending_lock = threading.Lock()
        self.started_at = time.monotonic()
        self.process.start()
        # Our copies of the child's ends: closed, so the child's exit reads as end of file.
        child_conn.close()
        child_notify.close()

    def send(self, message: Any) -> None:
        with self.send_lock:
            self.conn.send(message)

    def close(self) -> None:
        """Close the command pipe (from whichever thread gets here first)."""
        with self.send_lock, contextlib.suppress(OSError):
            self.conn.close()

    def fail_pending(self, why: str) -> None:
        with self.pending_lock:
            pending, self.pending = self.pending, {}
        for waiter in pending.values():
            waiter.why = why
            waiter.event.set()


class ProcessController:
    """`ControllerPort` over a controller process that this object starts and supervises.

    model: the robot. table: the active table (its file is what the process loads).
    data: the station's data folder (names the e-stop socket). settings, rate_hz: the
    loop's. plan_delay_s: an artificial planning delay (tests and benchmarks only).
    command_timeout_s: how long a command's answer is waited for before it is cancelled.
    drive: the drives the controller process commands (default: simulated, in it).
    """

    def __init__(
        self,
        model: Model,
        *,
        table: ActiveTable,
        data: Path,
        settings: ControllerSettings | None = None,
        rate_hz: float = 50.0,
        plan_delay_s: float = 0.0,
        command_timeout_s: float = CALL_TIMEOUT_S,
        drive: DriveConfig | None = None,
        record: bool = False,
    ) -> None:
        self.model = model
        self._drive = drive if drive is not None else DriveConfig()
        self._command_timeout_s = float(command_timeout_s)
        self._settings = settings if settings is not None else ControllerSettings()
        self._rate_hz = float(rate_hz)
        self._table: ActiveTable | None = table
        self._why_no_table: str | None = None
        self._address = estop_address(data)
        self._plan_delay_s = float(plan_delay_s)
        self._board = StateBoard.create()
        self._ring = StateBoard.create_ring() if record else None
        self._estop_socket = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self._estop_socket.setblocking(False)
        self._ids = itertools.count(1)
        self._lock = threading.RLock()
        self._state_changed = threading.Condition()
        self._mailboxes: list[Mailbox[ControllerState]] = []
        self._state: ControllerState | None = None
        self._seq = 0
        self._operator_reply: tuple[int, str | None] = (-1, None)
        self._generation: _Generation | None = None
        self._status: ControllerStatus = "not started"
        self._pid: int | None = None
        self._warm_up_s: float | None = None
        self._priority: str | None = None
        self._error: str | None = None
        self._restarts = 0
        self._last_loss: str | None = None
        self._ready = threading.Event()
        self._stopping = threading.Event()
        self._heartbeat: threading.Thread | None = None

    # ------------------------------------------------------------------ life cycle

    def start(self) -> None:
        """Spawn the controller process (idempotent); it says when it is ready."""
        with self._lock:
            if self._status != "not started":
                return
            self._status = "starting"
            self._spawn(self._config())
        self._heartbeat = threading.Thread(
            target=self._beat, name="emma-controller-heartbeat", daemon=True
        )
        self._heartbeat.start()

    def wait_ready(self, timeout_s: float) -> bool:
        """Wait until the controller ticks; False after `timeout_s` or if it failed."""
        return self._ready.wait(timeout_s) and self._status == "running"

    def stop(self, timeout_s: float = 10.0) -> None:
        """Bring the arm to rest, end the process (killed if it does not exit in time)."""
        self._stopping.set()
        with self._lock:
            generation, self._generation = self._generation, None
            self._status = "stopped"
        if generation is not None:
            waiter = self._register(generation)
            with contextlib.suppress(OSError, ValueError):
                generation.send(Shutdown(waiter[0]))
                waiter[1].event.wait(timeout_s)
            generation.process.join(timeout=2.0)
            if generation.process.is_alive():
                generation.process.kill()
                generation.process.join(timeout=2.0)
            generation.close()
        for mailbox in list(self._mailboxes):
            mailbox.close()
        self._mailboxes.clear()
        self._estop_socket.close()

    @property
    def board(self) -> StateBoard:
        """The shared memory where the controller publishes its state (the door reads it)."""
        return self._board

    @property
    def ring(self) -> StateBoard | None:
        """The ring where the controller publishes every state for the flight recorder
        (None: the station records nothing)."""
        return self._ring

    @property
    def estop_address(self) -> bytes:
        """The controller's e-stop socket (any process may send it a datagram)."""
        return self._address

    def health(self) -> ControllerHealth:
        with self._lock:
            return ControllerHealth(
                status=self._status,
                backend="process",
                pid=self._pid,
                restarts=self._restarts,
                last_loss=self._last_loss,
                warm_up_s=self._warm_up_s,
                error=self._error,
                priority=self._priority,
            )

    @property
    def running(self) -> bool:
        """True while the controller process ticks and answers."""
        return self._status == "running"

    @property
    def settings(self) -> ControllerSettings:
        return self._settings

    def inspect(self) -> Report:
        """The process's own figures (kernels compiled after it said ready)."""
        value = self._request(lambda id: Inspect(id))
        assert isinstance(value, Report)
        return value

    def timing(self, since_tick: int = 0) -> TickTiming:
        """The controller's recent tick periods and computing times after `since_tick`."""
        value = self._request(lambda id: Timing(id, since_tick))
        assert isinstance(value, TickTiming)
        return value

    # ------------------------------------------------------------------ the state

    @property
    def state(self) -> ControllerState:
        """The latest state the controller published (`ControllerUnavailableError` before
        its first)."""
        state = self._state
        if state is None:
            raise ControllerUnavailableError(self._unavailable_why())
        return state

    def subscribe(self, callback: Callable[[ControllerState], object]) -> Callable[[], None]:
        """Call `callback(state)` with each new state on its own thread."""
        mailbox: Mailbox[ControllerState] = Mailbox(callback)
        with self._lock:
            self._mailboxes.append(mailbox)
        if self._state is not None:
            mailbox.put(self._state)

        def unsubscribe() -> None:
            with self._lock:
                if mailbox in self._mailboxes:
                    self._mailboxes.remove(mailbox)
            mailbox.close()

        return unsubscribe

    def wait_state(
        self,
        after_tick: int,
        *,
        timeout_s: float,
        until: Callable[[ControllerState], bool] | None = None,
    ) -> ControllerState:
        """The first state after tick `after_tick` that passes `until`, or the latest once
        `timeout_s` has passed."""
        deadline = time.monotonic() + timeout_s
        with self._state_changed:
            while True:
                state = self.state
                if state.tick > after_tick and (until is None or until(state)):
                    return state
                left = deadline - time.monotonic()
                if left <= 0:
                    return state
                self._state_changed.wait(left)

    @property
    def operator(self) -> str | None:
        """Who holds control: from the latest reply when no state has shown it yet."""
        tick, operator = self._operator_reply
        state = self._state
        if state is None or state.tick <= tick:
            return operator
        return state.operator

    # ------------------------------------------------------------------ commands

    def claim_operator(self, client_id: str) -> bool:
        return bool(self._call("claim_operator", client_id))

    def release_operator(self, client_id: str) -> int:
        return int(self._call("release_operator", client_id))

    def operator_heartbeat(self, client_id: str) -> int:
        # Fire and forget: a heartbeat needs no answer, must not wait for one, and is
        # simply dropped while the controller is unavailable (it restarts latched).
        with contextlib.suppress(ControllerUnavailableError):
            self._call("operator_heartbeat", client_id, reply=False)
        return self._latest_tick()

    def operator_disconnected(self, client_id: str, reason: str | None = None) -> int:
        return int(self._call("operator_disconnected", client_id, reason))

    def set_mode(self, mode: str, *, client_id: str | None = None) -> int:
        return int(self._call("set_mode", mode, client_id=client_id))

    def set_target(self, target_ft: object, *, client_id: str | None = None) -> int:
        return int(self._call("set_target", _plain(target_ft), client_id=client_id))

    def set_joint_targets(self, q11: object, *, client_id: str | None = None) -> int:
        return int(self._call("set_joint_targets", _plain(q11), client_id=client_id))

    def jog(self, dq11: object, *, client_id: str | None = None) -> int:
        return int(self._call("jog", _plain(dq11), client_id=client_id))

    def servo(
        self,
        linear_ft_s: object,
        *,
        frame: str = "tank",
        gripper_rad_s: float = 0.0,
        client_id: str | None = None,
    ) -> ServoAnswer:
        answer = self._call(
            "servo",
            _plain(linear_ft_s),
            frame=frame,
            gripper_rad_s=gripper_rad_s,
            client_id=client_id,
        )
        return ServoAnswer(*answer)

    def set_speed_scale(self, scale: float, *, client_id: str | None = None) -> int:
        return int(self._call("set_speed_scale", scale, client_id=client_id))

    def reset(self, *, client_id: str | None = None) -> int:
        return int(self._call("reset", client_id=client_id))

    def start_sweep(self, points_ft: object, *, client_id: str | None = None) -> int:
        return int(self._call("start_sweep", _plain(points_ft), client_id=client_id))

    def pause_task(self, *, client_id: str | None = None) -> int:
        return int(self._call("pause_task", client_id=client_id))

    def resume_task(self, *, client_id: str | None = None) -> int:
        return int(self._call("resume_task", client_id=client_id))

    def cancel_task(self, *, client_id: str | None = None) -> int:
        return int(self._call("cancel_task", client_id=client_id))

    def set_table(self, active: ActiveTable) -> int:
        """Make the controller load `active`'s file and use it (only when stopped at rest)."""
        tick = int(self._request(lambda id: SetTable(id, active.path)))
        with self._lock:
            self._table, self._why_no_table = active, None
        return tick

    def set_world(self, model: Model, active: ActiveTable | None, why_none: str | None) -> int:
        """Make the controller run `model` with `active`'s table or none (only when stopped
        at rest); a restart after a loss starts on them."""
        path = None if active is None else active.path
        tick = int(self._request(lambda id: SetWorld(id, model, path, why_none)))
        with self._lock:
            self.model, self._table, self._why_no_table = model, active, why_none
        return tick

    def estop(self, reason: str = "operator", *, client_id: str | None = None) -> int:
        """Send an e-stop on its own path: one datagram, no lock, no answer awaited. Sent in
        every status: a controller that is not there restarts latched anyway."""
        try:
            self._estop_socket.sendto(EstopRequest(reason, client_id).encode(), self._address)
        except OSError as error:
            log.warning(
                "e-stop datagram not delivered (%s); the controller is %s", error, self._status
            )
        return self._latest_tick()

    # ------------------------------------------------------------------ the pipe

    def _call(self, method: str, *args: Any, reply: bool = True, **kwargs: Any) -> Any:
        return self._request(lambda id: Call(id, method, args, kwargs, reply), reply=reply)

    def _register(self, generation: _Generation) -> tuple[int, _Pending]:
        id = next(self._ids)
        waiter = _Pending()
        with generation.pending_lock:
            generation.pending[id] = waiter
        return id, waiter

    def _request(self, make: Callable[[int], Any], *, reply: bool = True) -> Any:
        generation = self._generation
        if self._status != "running" or generation is None:
            raise ControllerUnavailableError(self._unavailable_why())
        if not reply:
            with contextlib.suppress(OSError, ValueError):
                generation.send(make(0))
            return None
        id, waiter = self._register(generation)
        try:
            generation.send(make(id))
        except (OSError, ValueError) as error:
            raise ControllerUnavailableError(f"the controller process is gone ({error})") from None
        timeout_s = self._command_timeout_s
        if not waiter.event.wait(timeout_s):
            # Never an answer that says "refused" while the command may still act: it is
            # cancelled in the controller, and its own answer (done, or cancelled) tells.
            with contextlib.suppress(OSError, ValueError):
                generation.send(Cancel(id))
            if not waiter.event.wait(CANCEL_GRACE_S):
                with generation.pending_lock:
                    generation.pending.pop(id, None)
                # Not even the cancel was answered: the command's fate is unknown, so the
                # arm is stopped (latched) before the answer says it was refused.
                self.estop(f"a command was not answered within {timeout_s:g} s")
                raise ControllerUnavailableError(
                    f"the controller did not answer within {timeout_s + CANCEL_GRACE_S:g} s: "
                    "the command is refused and the arm was e-stopped, so that it cannot "
                    "take effect unseen"
                )
        answer = waiter.reply
        if answer is None:
            raise ControllerUnavailableError(waiter.why or self._unavailable_why())
        self._operator_reply = (answer.tick, answer.operator)
        if answer.error is not None:
            raise answer.error
        return answer.value

    def _latest_tick(self) -> int:
        state = self._state
        return -1 if state is None else state.tick

    def _unavailable_why(self) -> str:
        status = self._status
        if status == "starting":
            return "the controller is starting: compiling kernels (first start only); retry shortly"
        if status in ("lost", "restarting"):
            return (
                f"the controller process was lost ({self._last_loss}); it is restarting, "
                "stopped with the e-stop latched"
            )
        if status == "stopped":
            return "the controller has stopped (the station is shutting down)"
        if self._error is not None:
            return f"the controller could not start: {self._error}"
        return f"the controller is {status}"

    # ------------------------------------------------------------------ the process

    def _config(
        self, *, initial_q: Any = None, estop_reason: str | None = None
    ) -> ControllerConfig:
        return ControllerConfig(
            model=self.model,
            table_path=None if self._table is None else self._table.path,
            why_no_table=self._why_no_table,
            rate_hz=self._rate_hz,
            settings=self._settings,
            estop_address=self._address,
            initial_q=None if initial_q is None else tuple(float(v) for v in initial_q),
            estop_reason=estop_reason,
            plan_delay_s=self._plan_delay_s,
            drive=self._drive,
            ring_memory=None if self._ring is None else self._ring.memory,
        )

    def _spawn(self, config: ControllerConfig) -> None:
        generation = _Generation(config, self._board)
        self._generation = generation
        self._pid = generation.process.pid
        for target, name in ((self._read, "replies"), (self._dispatch, "states")):
            threading.Thread(
                target=target, args=(generation,), name=f"emma-controller-{name}", daemon=True
            ).start()

    def _read(self, generation: _Generation) -> None:
        while True:
            try:
                message = generation.conn.recv()
            except (EOFError, OSError):
                return
            if isinstance(message, Reply):
                with generation.pending_lock:
                    waiter = generation.pending.pop(message.id, None)
                if waiter is not None:
                    waiter.reply = message
                    waiter.event.set()
            elif isinstance(message, Ready):
                with self._lock:
                    if self._generation is generation:
                        self._status = "running"
                        self._warm_up_s = message.warm_up_s
                        self._priority = message.priority
                        self._error = None
                self._ready.set()
                log.info(
                    "controller process %d ready (kernels %.2f s)", message.pid, message.warm_up_s
                )
            elif isinstance(message, Failed):
                with self._lock:
                    self._error = message.error
                log.error("controller process could not start: %s", message.error)

    def _dispatch(self, generation: _Generation) -> None:
        fd = generation.notify.fileno()
        while True:
            try:
                data = os.read(fd, 4096)
            except OSError:
                data = b""
            if not data:
                break
            self._take_latest()
        generation.process.join(timeout=5.0)
        generation.notify.close()
        self._on_exit(generation)

    def _take_latest(self) -> None:
        seq, data = self._board.latest()
        if data is None or seq == self._seq:
            return
        state: ControllerState = pickle.loads(data)
        self._seq = seq
        with self._state_changed:
            self._state = state
            self._state_changed.notify_all()
        for mailbox in list(self._mailboxes):
            mailbox.put(state)

    def _on_exit(self, generation: _Generation) -> None:
        """The process of `generation` is gone: report it, restart latched."""
        code = generation.process.exitcode
        why = self._loss_reason or f"the controller process exited (code {code})"
        self._loss_reason = None
        generation.fail_pending(f"the controller process was lost: {why}")
        generation.close()
        with self._lock:
            if self._generation is not generation or self._stopping.is_set():
                return
            failed = self._error
            self._status = "lost"
            self._last_loss = why if failed is None else f"{why}: {failed}"
        log.error("controller lost: %s", self._last_loss)
        if failed is not None and self._state is None:
            return  # it never started: the error stands, nothing to restart from
        state = self._state
        with self._lock:
            if self._stopping.is_set():
                return
            self._status = "restarting"
            self._restarts += 1
            self._spawn(
                self._config(
                    initial_q=None if state is None else state.q_measured,
                    estop_reason=f"controller restarted after a loss ({why})",
                )
            )

    _loss_reason: str | None = None

    def _beat(self) -> None:
        """Bump the heartbeat; kill a controller that went silent (hung) so it restarts."""
        watch = HangWatch(self._board.sequence, time.monotonic())
        while not self._stopping.wait(HEARTBEAT_PERIOD_S):
            self._board.beat()
            generation = self._generation
            if generation is None:
                continue
            now = time.monotonic()
            silent = watch.silent_s(self._board.sequence, now, generation.started_at)
            limit = HANG_TIMEOUT_S if self._status == "running" else START_TIMEOUT_S
            if silent > limit and generation.process.is_alive():
                self._loss_reason = f"the controller hung: no state for {silent:.1f} s; killed"
                log.error("%s", self._loss_reason)
                generation.process.kill()


class HangWatch:
    """How long the controller's board has gone without a new state, as one watcher sees it.

    Judged from the board itself: a web tier too busy to read the states (its dispatcher
    starved) never makes a healthy loop look hung. Nor does the watcher waking late (a busy
    web tier held the interpreter): what it did not watch counts for nothing, only a
    silence it sees from start to end.
    """

    def __init__(self, sequence: int, now: float) -> None:
        self.sequence, self.changed_at, self.looked = sequence, now, now

    def silent_s(self, sequence: int, now: float, started_at: float) -> float:
        """Seconds of silence at `now`, the board showing `sequence`; none before
        `started_at` (the process's start)."""
        if now - self.looked > STARVED_S:
            self.changed_at = now  # asleep since it last looked: it saw nothing
        self.looked = now
        if sequence != self.sequence:
            self.sequence, self.changed_at = sequence, now
        return now - max(self.changed_at, started_at)


def _plain(value: object) -> object:
    """Numbers and mappings as they are; arrays as lists (pickle either way; this keeps
    the message small and free of read-only flags)."""
    tolist = getattr(value, "tolist", None)
    return tolist() if callable(tolist) else value


__all__ = ["ProcessController"]
