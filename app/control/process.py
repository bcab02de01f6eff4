"""The controller process: the control loop on its own interpreter, apart from the web tier.

`run_controller` is the process's entry point (spawned by `app.control.client`). It binds
the e-stop socket first (e-stops sent during start-up wait there and latch on the first
tick), loads the table, compiles or loads every kernel (`emma.control.warmup`), and only then
says `Ready` and starts ticking. Three threads:

- the tick (the main thread, `Controller.run`): drains the e-stop socket, notes the
  station's heartbeat, ticks, writes the state to the board and wakes the station;
- the command thread: serves the station's `Call`s in order, planning robotic targets off
  the tick; at end of file (the station is gone) it makes the loop stop the arm;
- nothing else: no lock of the tick's is ever held by the station.

The process ignores SIGINT (Ctrl-C in a terminal reaches the whole process group; the
station decides how to stop). It exits after a `Shutdown`, or once the arm is at rest when
the station is gone.
"""

from __future__ import annotations

import contextlib
import gc
import logging
import os
import pickle
import queue
import signal
import socket
import sys
import threading
import time
from collections import deque
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

from app.control.board import StateBoard
from app.control.messages import (
    CANCELLABLE,
    COMMANDS,
    ESTOP_DATAGRAM_MAX,
    Call,
    Cancel,
    ControllerConfig,
    EstopAck,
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
)
from app.control.planner import PlannerConfig, ProcessPlanning
from app.drive.config import open_drive

log = logging.getLogger("emma.control.controller-process")

DRIVE_CONNECT_S = 5.0
"""How long a new controller process waits for the drive controller's first feedback (it
starts from the measured angles); without it, it starts with the link lost, latched."""

SWITCH_INTERVAL_S = 0.0001
"""The interpreter's thread switch interval here: each time the tick wants the GIL back
(after every kernel, which runs without it) it waits at most this long for the command
thread, which may be planning, to hand it over."""
GC_YOUNG_EVERY_TICKS = 25
"""The young generations are collected after every 25th tick (half a second)..."""
GC_FULL_EVERY_TICKS = 3000
"""...and everything once a minute (all in the slack after a tick)."""
ORPHAN_REST_TIMEOUT_S = 60.0
"""With the station gone, the process exits once the arm rests, or after this long."""


def run_controller(
    config: ControllerConfig, commands: Connection, notify: Connection, memory: Any
) -> None:
    """The controller process's main function."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    logging.basicConfig(level=logging.INFO, format="emma controller: %(message)s")
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    estop_socket = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    try:
        estop_socket.bind(config.estop_address)
        host = _Host(config, commands, notify, StateBoard(memory), estop_socket)
    except Exception as error:
        commands.send(Failed(f"{type(error).__name__}: {error}"))
        return
    host.run()


TICK_PRIORITY = 10
"""The tick thread's real-time (SCHED_FIFO) priority, where the system allows it."""


def _raise_priority() -> str:
    """Ask the scheduler to run the calling thread (the tick) first when it wakes.

    SCHED_FIFO where allowed (root, or CAP_SYS_NICE, or an rtprio limit: what control loops
    run as); else a nice of -10 (root only); else as it is. The tick sleeps most of each
    period, so a real-time priority costs the machine nothing and stops a busy web tier,
    training workers or clients from delaying its wake-ups. Returns what was obtained.
    """
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(TICK_PRIORITY))
        return f"SCHED_FIFO {TICK_PRIORITY}"
    except (OSError, AttributeError):
        pass
    try:
        os.setpriority(os.PRIO_PROCESS, 0, -10)
        return "nice -10"
    except (OSError, AttributeError):
        return "normal (no permission for a higher priority)"


class _Host:
    """The controller, its inputs and outputs, inside the controller process."""

    def __init__(
        self,
        config: ControllerConfig,
        commands: Connection,
        notify: Connection,
        board: StateBoard,
        estop_socket: socket.socket,
    ) -> None:
        from emma.arm._kernels import specializations
        from emma.control.clock import RealClock
        from emma.control.controller import Controller
        from emma.control.warmup import compiling, warm_up
        from emma.ik.table_ik import TableIK
        from emma.tables.table import load_table

        self._config = config
        self._commands = commands
        self._notify_fd = notify.fileno()
        os.set_blocking(self._notify_fd, False)
        self._notify = notify  # kept open: its end of file tells the station we are gone
        self._board = board
        self._ring = None if config.ring_memory is None else StateBoard(config.ring_memory)
        self._estop = estop_socket
        self._acks: deque[Any] = deque()
        self._halt = threading.Event()
        self._orphaned_at: float | None = None
        self._shutdown_id: int | None = None
        self._heartbeats = board.heartbeats
        self._send_lock = threading.Lock()
        self._reasons: tuple[str, ...] = ()
        self._work: queue.SimpleQueue[Any] = queue.SimpleQueue()
        self._cancelled: set[int] = set()
        self._cancel_lock = threading.Lock()

        model = config.model
        path = config.table_path
        # Plans are made in a process of their own (`app.control.planner`): it loads the
        # same table and warms up meanwhile (after this process, on a first start: one
        # process compiles at a time, the others load what it compiled).
        self._planning = ProcessPlanning(
            PlannerConfig(model, path, config.rate_hz, config.settings, config.plan_delay_s)
        )
        planner = threading.Thread(target=self._start_planner, name="emma-planner-start")
        planner.start()
        with compiling():
            ik = None if path is None else TableIK(model, load_table(path, model)).share()
            warm = warm_up(model, ik)
        planner.join()
        initial_q = None if config.initial_q is None else np.asarray(config.initial_q, dtype=float)
        drive = open_drive(
            config.drive,
            rate_hz=config.rate_hz,
            feedback_timeout_s=config.settings.feedback_timeout_s,
        )
        if drive is not None:
            # A real arm is where its encoders say: the controller starts from there.
            first = drive.wait_connected(DRIVE_CONNECT_S)
            if first is not None:
                initial_q = np.asarray(first.q, dtype=float)
            else:
                log.error("no feedback from %s yet: %s", config.drive.url, drive.link())
        self.controller = Controller(
            model,
            ik,
            clock=RealClock(),
            rate_hz=config.rate_hz,
            settings=config.settings,
            initial_q=initial_q,
            estop_reason=config.estop_reason,
            planning=self._planning,
            drive=drive,
        )
        if ik is None:
            self.controller.set_ik(None, why_none=config.why_no_table)
        self._ready_specializations = specializations()
        self._warm_up_s = warm.seconds
        self._publish(self.controller.state)
        # The collector runs on the tick's schedule, not when an allocation happens to
        # trigger it (a full collection at the wrong moment is a late tick): what exists
        # now is frozen out of every collection, and `_outputs` collects in the slack
        # after a tick.
        gc.collect()
        gc.freeze()
        gc.disable()

    def _start_planner(self) -> None:
        try:
            self._planning.start()
        except Exception as error:  # it is started again on the first plan
            log.error("the planner did not start: %s", error)

    # ------------------------------------------------------------------ the loop

    def run(self) -> None:
        threading.Thread(target=self._receive, name="emma-pipe", daemon=True).start()
        threading.Thread(target=self._serve, name="emma-commands", daemon=True).start()
        # The tick thread (this one) gets the priority, and the e-stop listener with it.
        priority = _raise_priority()
        threading.Thread(target=self._listen, name="emma-estop", daemon=True).start()
        self._send(Ready(os.getpid(), self._warm_up_s, self._ready_specializations, priority))
        self.controller.run(self._halt, before_tick=self._inputs, after_tick=self._outputs)
        self._planning.close()
        self.controller.close()
        state = self.controller.state
        why = "shutdown" if self._shutdown_id is not None else "the station is gone"
        rest = "at rest" if state.at_rest else "NOT at rest"
        log.info("exiting (%s): tick %d, mode %s, arm %s", why, state.tick, state.mode, rest)
        if self._shutdown_id is not None:
            self._send(self._reply(self._shutdown_id, None))

    def _listen(self) -> None:
        """The e-stop socket's own thread: each datagram, stamped as it arrives, becomes a
        request the next tick latches first (no lock: a deque append)."""
        while not self._halt.is_set():
            try:
                data, sender = self._estop.recvfrom(ESTOP_DATAGRAM_MAX)
            except InterruptedError:
                continue
            except OSError:
                if self._halt.is_set():
                    return
                log.exception("e-stop socket failed; stopping the arm")
                self.controller.estop("the e-stop socket failed")
                return
            received = self.controller.clock.now()
            request = EstopRequest.decode(data)
            self.controller.estop(request.reason, client_id=request.by, received_s=received)
            if sender:
                self._acks.append(sender)

    def _inputs(self) -> None:
        """Before each tick: the station's heartbeat."""
        beats = self._board.heartbeats
        if beats != self._heartbeats:
            self._heartbeats = beats
            self.controller.link_heartbeat()

    def _outputs(self, state: Any) -> None:
        """After each tick: the state to the board, a byte to wake the station, e-stop acks,
        and the way out once a shutdown or an orphaned arm has come to rest."""
        self._publish(state)
        if state.stop_reasons != self._reasons:
            for reason in state.stop_reasons:
                if reason not in self._reasons:
                    log.warning("tick %d: %s", state.tick, reason)
            self._reasons = state.stop_reasons
        while state.estopped and self._acks:
            with contextlib.suppress(OSError):
                self._estop.sendto(
                    EstopAck(state.tick, state.time_s).encode(), self._acks.popleft()
                )
        if state.tick % GC_YOUNG_EVERY_TICKS == 0:
            gc.collect(1 if state.tick % GC_FULL_EVERY_TICKS else 2)
        if self._shutdown_id is not None and state.at_rest:
            self._halt.set()
        if self._orphaned_at is not None and (
            state.at_rest or time.monotonic() - self._orphaned_at > ORPHAN_REST_TIMEOUT_S
        ):
            self._halt.set()

    def _publish(self, state: Any) -> None:
        data = pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)
        for board in (self._board, self._ring):
            if board is None:
                continue
            try:
                board.publish(data)
            except ValueError:
                # A path too long for a slot: publish the state without its preview.
                from dataclasses import replace

                board.publish(pickle.dumps(replace(state, path_ft=None)))
        with contextlib.suppress(BlockingIOError, BrokenPipeError):
            os.write(self._notify_fd, b"\0")

    # ------------------------------------------------------------------ commands

    def _receive(self) -> None:
        """The pipe's own thread: a `Cancel` is taken at once (even while a call plans);
        everything else waits its turn on the command thread."""
        while True:
            try:
                message = self._commands.recv()
            except (EOFError, OSError):
                self._orphaned_at = time.monotonic()
                self.controller.link_lost("link lost: the station's process is gone")
                self._work.put(None)
                return
            if isinstance(message, Cancel):
                with self._cancel_lock:
                    self._cancelled.add(message.id)
                continue
            self._work.put(message)

    def _is_cancelled(self, id: int) -> bool:
        with self._cancel_lock:
            return id in self._cancelled

    def _serve(self) -> None:
        while True:
            message = self._work.get()
            if message is None:
                return
            try:
                answer = self._handle(message)
            except BaseException as error:  # a command never takes the process down
                answer = self._reply(getattr(message, "id", -1), None, _portable(error))
            finally:
                with self._cancel_lock:
                    self._cancelled.discard(getattr(message, "id", -1))
            if answer is not None:
                self._send(answer)

    def _handle(self, message: Any) -> Reply | None:
        from emma.control.controller import CancelledCommandError
        from emma.errors import EmmaError

        if isinstance(message, Call):
            if message.method not in COMMANDS:
                raise EmmaError(f"the controller has no command {message.method!r}")
            kwargs = dict(message.kwargs)
            if self._is_cancelled(message.id):
                error = CancelledCommandError(
                    f"{message.method} cancelled before it ran: its sender stopped waiting; "
                    "nothing moved for it"
                )
                return self._reply(message.id, None, error) if message.reply else None
            if message.method in CANCELLABLE:
                kwargs["cancelled"] = lambda: self._is_cancelled(message.id)
            try:
                value = getattr(self.controller, message.method)(*message.args, **kwargs)
            except EmmaError as error:
                return self._reply(message.id, None, error) if message.reply else None
            return self._reply(message.id, value) if message.reply else None
        if isinstance(message, SetTable):
            return self._reply(message.id, self._set_table(message))
        if isinstance(message, SetWorld):
            return self._reply(message.id, self._set_world(message))
        if isinstance(message, Inspect):
            from emma.arm._kernels import specializations

            after = specializations() - self._ready_specializations
            web = tuple(m for m in ("fastapi", "starlette", "uvicorn", "viser") if m in sys.modules)
            return self._reply(message.id, Report(os.getpid(), after, web))
        if isinstance(message, Timing):
            return self._reply(message.id, self.controller.timing(message.since_tick))
        if isinstance(message, Shutdown):
            self._stop_for_shutdown()
            self._shutdown_id = message.id
            return None
        raise EmmaError(f"the controller does not understand {type(message).__name__}")

    def _set_table(self, message: SetTable) -> int:
        from emma.ik.table_ik import TableIK
        from emma.tables.table import load_table

        model = self.controller.model
        tick = self.controller.set_ik(TableIK(model, load_table(message.path, model)).share())
        self._planning.set_context(model, message.path)
        return tick

    def _set_world(self, message: SetWorld) -> int:
        from emma.ik.table_ik import TableIK
        from emma.tables.table import load_table

        model = message.model
        path = message.table_path
        ik = None if path is None else TableIK(model, load_table(path, model)).share()
        tick = self.controller.set_model(model, ik, why_none=message.why_none)
        self._planning.set_context(model, path)
        return tick

    def _stop_for_shutdown(self) -> None:
        from emma.errors import EmmaError

        try:
            self.controller.set_mode("stopped", client_id=self.controller.operator)
        except EmmaError:
            self.controller.estop("station shutting down")

    def _reply(self, id: int, value: Any, error: BaseException | None = None) -> Reply:
        state = self.controller.state
        return Reply(id, value, error, state.tick, self.controller.operator)

    def _send(self, message: Any) -> None:
        with self._send_lock, contextlib.suppress(OSError, ValueError):
            self._commands.send(message)


def _portable(error: BaseException) -> BaseException:
    """`error` if it survives pickling, else an `EmmaError` that says what it was."""
    from emma.errors import EmmaError

    try:
        pickle.loads(pickle.dumps(error))
    except Exception:
        return EmmaError(f"internal error in the controller: {type(error).__name__}: {error}")
    if isinstance(error, EmmaError):
        return error
    return EmmaError(f"internal error in the controller: {type(error).__name__}: {error}")


__all__ = ["run_controller"]
