"""The replay's panel: the timeline's controls and the state, world and audit trail as
they were at the time shown.

One panel for every browser (`server.gui`): a replay has one playhead. Its controls move
the playhead only (`Timeline`); nothing here reaches an arm. The read-outs are built by
pure functions of a recorded state (`state_markdown`, `joints_markdown`,
`audit_markdown`), tested without viser.
"""

from __future__ import annotations

import html
import math
from collections.abc import Callable
from datetime import UTC, datetime
from typing import Any, Protocol

import numpy as np
import viser

from app.replay.index import (
    AuditEntry,
    Event,
    EventKind,
    RecordedWorld,
    Recording,
    audit_words,
)
from app.replay.playhead import SPEEDS
from app.scene.palette import STATUS_LIMITED, STATUS_OK, STATUS_STOPPED
from app.ui._adapters import drive_words
from app.ui._camera import VIEWS
from app.ui._view import format_length, format_point
from emma.arm.spec import JOINT_NAMES
from emma.control.state import ControllerState

BANNER = "REPLAY — not live"
PLAY_LABEL, PAUSE_LABEL = "Play", "Pause"
SPEED_LABEL = "Speed"
TIME_LABEL = "Time (s)"
STEP_LABEL = "Step"
STEP_BACK, STEP_FORWARD = "◀ tick", "tick ▶"
PREVIOUS, NEXT = "◀ previous", "next ▶"
JUMPS: dict[str, tuple[EventKind, ...]] = {
    "Stop or e-stop": ("estop", "stop"),
    "Fault": ("fault",),
    "Command": ("command", "refusal"),
}
"""The timeline's jump rows: their label, and the kinds of event each jumps between."""
CAMERA_LABEL = "Camera"
AUDIT_LINES = 8
"""Audit records listed around the time shown."""
TIME_STEP_S = 0.01


def speed_label(speed: float) -> str:
    return f"{speed:g}×"


class Timeline(Protocol):
    """What the panel's controls do: move the replay's playhead (never an arm)."""

    def play(self) -> None: ...
    def pause(self) -> None: ...
    def set_speed(self, speed: float) -> None: ...
    def seek_s(self, seconds: float) -> None: ...
    def step(self, ticks: int) -> None: ...
    def jump(self, kinds: tuple[EventKind, ...], forward: bool) -> object: ...
    def set_view(self, client: viser.ClientHandle, view: str) -> None: ...


class TimelinePanel:
    """The replay's GUI on `gui` for `recording`; `show` redraws the read-outs."""

    def __init__(self, gui: viser.GuiApi, recording: Recording, timeline: Timeline) -> None:
        self._recording = recording
        self.banner = gui.add_html(banner_html(recording), order=0)
        self.status = gui.add_html("", order=0.1)
        with gui.add_folder("Timeline", order=1):
            self.time = gui.add_slider(
                TIME_LABEL,
                min=0.0,
                max=max(math.ceil(recording.duration_s / TIME_STEP_S) * TIME_STEP_S, TIME_STEP_S),
                step=TIME_STEP_S,
                initial_value=0.0,
                hint="Seconds from the recording's first state",
            )
            self.play = gui.add_button(PLAY_LABEL, icon=viser.Icon.PLAYER_PLAY)
            self.pause = gui.add_button(PAUSE_LABEL, icon=viser.Icon.PLAYER_PAUSE, visible=False)
            self.speed = gui.add_dropdown(
                SPEED_LABEL, tuple(speed_label(s) for s in SPEEDS), initial_value="1×"
            )
            self.step = gui.add_button_group(STEP_LABEL, (STEP_BACK, STEP_FORWARD))
            self.jumps: dict[str, viser.GuiButtonGroupHandle] = {}
            for label, kinds in JUMPS.items():
                row = gui.add_button_group(label, (PREVIOUS, NEXT), hint=_jump_hint(kinds))
                row.on_click(self._jump_callback(timeline, kinds))
                self.jumps[label] = row
            self.views = gui.add_button_group(CAMERA_LABEL, VIEWS)
        with gui.add_folder("State", order=2):
            self.readout = gui.add_markdown("")
        with gui.add_folder("Audit trail", order=3):
            self.audit = gui.add_markdown("")
        with gui.add_folder("Joints (deg)", order=4):
            self.joints = gui.add_markdown("")

        self.time.on_update(_by_a_person(lambda value, _: timeline.seek_s(float(value))))
        self.play.on_click(_by_a_person(lambda value, _: timeline.play()))
        self.pause.on_click(_by_a_person(lambda value, _: timeline.pause()))
        self.speed.on_update(
            _by_a_person(lambda value, _: timeline.set_speed(float(str(value).rstrip("×"))))
        )
        self.step.on_click(
            _by_a_person(lambda value, _: timeline.step(-1 if value == STEP_BACK else 1))
        )
        self.views.on_click(
            _by_a_person(lambda value, client: timeline.set_view(client, str(value)))
        )

    @staticmethod
    def _jump_callback(
        timeline: Timeline, kinds: tuple[EventKind, ...]
    ) -> Callable[[viser.GuiEvent[Any]], None]:
        return _by_a_person(lambda value, _: timeline.jump(kinds, value == NEXT))

    def show(
        self,
        state: ControllerState,
        *,
        k: int,
        time_ns: int,
        playing: bool,
        world: RecordedWorld | None,
    ) -> None:
        """Draw the read-outs of state `k` (shown at `time_ns`); viser sends only what
        changed."""
        recording = self._recording
        _assign(self.time, round((time_ns - recording.start_ns) / 1e9, 2))
        self.play.visible = not playing
        self.pause.visible = playing
        last = recording.previous_event(time_ns + 1, ("estop", "stop", "fault", "refusal"))
        _set(self.status, status_html(state))
        _set(
            self.readout,
            state_markdown(
                state,
                k=k,
                count=len(recording),
                time_ns=time_ns,
                start_ns=recording.start_ns,
                end_ns=recording.end_ns,
                world=world,
                last_event=last,
            ),
        )
        _set(self.joints, joints_markdown(state))
        _set(self.audit, audit_markdown(recording.audit_around(time_ns, AUDIT_LINES), time_ns))

    def show_speed(self, speed: float) -> None:
        _assign(self.speed, speed_label(speed))


def _by_a_person(
    action: Callable[[Any, viser.ClientHandle], object],
) -> Callable[[viser.GuiEvent[Any]], None]:
    """A callback that calls `action(the element's value, the browser)` for a person's
    input. Events without a client are the panel's own updates (viser calls the callbacks
    of a value set on the server too)."""

    def callback(event: viser.GuiEvent[Any]) -> None:
        if event.client is not None:
            action(event.target.value, event.client)

    return callback


def _jump_hint(kinds: tuple[EventKind, ...]) -> str:
    words = {
        "estop": "the e-stop latched",
        "stop": "a new stop reason",
        "fault": "a fault latched",
        "command": "an audit record",
        "refusal": "a command the controller refused",
    }
    return "Jump to " + " or ".join(words[k] for k in kinds)


def _assign(handle: Any, value: object) -> None:
    # viser skips a value that did not change: only a move is sent.
    handle.value = value


def _set(handle: Any, content: str) -> None:
    if handle.content != content:
        handle.content = content


def _clock(time_ns: int) -> str:
    at = datetime.fromtimestamp(time_ns / 1e9, UTC)
    return at.strftime("%Y-%m-%d %H:%M:%S.") + f"{at.microsecond // 1000:03d} UTC"


def banner_html(recording: Recording) -> str:
    """The panel's title: REPLAY — not live, the file, its span, whether it is whole."""
    whole = "" if recording.complete else " · cut short (its recorder was killed)"
    return (
        '<div data-emma-replay="1" style="background:#5b2a86;color:white;padding:8px 10px;'
        f'border-radius:6px;font-weight:700;font-size:16px">{BANNER}'
        '<div style="font-weight:400;font-size:12px">'
        f"{html.escape(recording.path.name)} · {len(recording)} states · "
        f"{recording.duration_s:.1f} s{whole}</div></div>"
    )


def status_html(state: ControllerState) -> str:
    """The arm as it was: E-STOP, FAULT, STOPPED or its mode, coloured as the live panel's."""
    if state.estopped:
        color, text = STATUS_STOPPED, "E-STOP LATCHED"
    elif state.fault:
        color, text = STATUS_STOPPED, f"FAULT: {state.fault}"
    elif state.stop_reasons:
        color, text = STATUS_STOPPED, "STOPPED: " + "; ".join(state.stop_reasons)
    elif state.mode == "stopped":
        color, text = STATUS_STOPPED, "STOPPED"
    elif state.limits:
        color, text = STATUS_LIMITED, f"{state.mode.upper()}, limited: " + "; ".join(state.limits)
    else:
        color, text = STATUS_OK, state.mode.upper()
    return (
        f'<div style="background:{color};color:white;padding:6px 10px;border-radius:6px;'
        f'font-weight:600;font-size:14px" data-emma-status="{state.mode}">'
        f"{html.escape(text)}</div>"
    )


def state_markdown(
    state: ControllerState,
    *,
    k: int,
    count: int,
    time_ns: int,
    start_ns: int,
    end_ns: int,
    world: RecordedWorld | None = None,
    last_event: Event | None = None,
) -> str:
    """The state shown, in the operator's units: time, tick, mode, stops, TCP, clearance."""
    target = "none" if state.target_ft is None else format_point(np.asarray(state.target_ft))
    rows = [
        f"**Time** {(time_ns - start_ns) / 1e9:.3f} s of {(end_ns - start_ns) / 1e9:.3f} s, "
        f"{_clock(time_ns)}",
        f"**Tick** {state.tick} (state {k + 1} of {count})",
        f"**Mode** {state.mode}; **E-stop** {'LATCHED' if state.estopped else 'not latched'}",
        "**Stops** " + ("; ".join(state.stop_reasons) if state.stop_reasons else "none"),
        f"**Fault** {state.fault or 'none'}",
        f"**TCP** {format_point(np.asarray(state.tcp_ft))}",
        f"**Target** {target}",
        f"**Clearance** tank {format_length(state.tank_clearance_ft)}, "
        f"self {format_length(state.self_clearance_ft)}",
        "**Limits** " + ("; ".join(state.limits) if state.limits else "none active"),
    ]
    if state.rejected:
        rows.append(f"**Refused** {state.rejected}")
    drive = drive_words(state)
    if drive:
        rows.append(f"**Drives** {drive}")
    if world is not None:
        rows.append(f"**World** {world.world.name} (revision {world.world.revision})")
    if last_event is not None:
        ago = (time_ns - last_event.time_ns) / 1e9
        rows.append(f"**Last event** {ago:.2f} s before: {last_event.text}")
    return "  \n".join(rows)


def joints_markdown(state: ControllerState) -> str:
    """The 20 joints' measured and commanded angles, in degrees."""
    measured = np.degrees(np.asarray(state.q_measured, dtype=float))
    commanded = np.degrees(np.asarray(state.q_commanded, dtype=float))
    lines = ["| joint | measured | commanded |", "| --- | ---: | ---: |"]
    lines += [
        f"| {name} | {a:.2f} | {c:.2f} |"
        for name, a, c in zip(JOINT_NAMES, measured, commanded, strict=True)
    ]
    return "\n".join(lines)


def audit_markdown(entries: list[AuditEntry], time_ns: int) -> str:
    """The audit records around `time_ns`, one line each; those after it marked later."""
    if not entries:
        return "No audit record in this recording."
    lines = []
    for entry in entries:
        when = (entry.time_ns - time_ns) / 1e9
        mark = "later" if when > 0 else "before"
        lines.append(f"`{abs(when):.2f} s {mark}` {audit_words(entry.record)}")
    return "  \n".join(lines)


__all__ = [
    "BANNER",
    "JUMPS",
    "Timeline",
    "TimelinePanel",
    "audit_markdown",
    "banner_html",
    "joints_markdown",
    "speed_label",
    "state_markdown",
    "status_html",
]
