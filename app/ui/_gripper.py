"""The gripper camera: a picture a few times a second for each browser that asked for one,
rendered by that browser's own page (viser's `get_render`), in a thread of its own.
"""

from __future__ import annotations

import threading
import time
from typing import TYPE_CHECKING

import numpy as np

from app.ui._adapters import log_once
from app.ui._camera import GRIPPER_FOV_RAD, gripper_camera

if TYPE_CHECKING:
    from app.ui._server import StationUi, _Session

CAMERA_FPS = 3.0
"""The gripper camera's pictures a second (each rendered by the browser's own page)."""
CAMERA_WIDTH, CAMERA_HEIGHT = 240, 180
CAMERA_TIMEOUT_S = 3.0
CAMERA_BACKOFF_MAX_S = 30.0
"""A page that renders no picture is asked again after 1, 2, 4 ... s, at most this."""


class GripperFeed:
    """The gripper camera's pictures for the browsers that turned it on."""

    def __init__(self, ui: StationUi) -> None:
        self._ui = ui
        self._wake = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="emma-ui-camera", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def wake(self) -> None:
        """A browser turned its camera on or off: look again now."""
        self._wake.set()

    def join(self, timeout_s: float) -> None:
        self._wake.set()
        self._thread.join(timeout=timeout_s)

    def _loop(self) -> None:
        """Each browser that asked for it gets a picture from the gripper camera, rendered
        by its own page, at most `CAMERA_FPS` a second, one request at a time. A page that
        does not render in time (software WebGL on a loaded machine) is asked again only
        after a back-off that doubles, up to `CAMERA_BACKOFF_MAX_S`: the camera never
        floods a slow page, and its panel says why there is no picture."""
        while not self._ui._stopping.is_set():
            with self._ui._lock:
                sessions = [s for s in self._ui._sessions.values() if s.camera_on]
            now = time.monotonic()
            due = [s for s in sessions if s.camera_next <= now]
            if not sessions:
                self._wake.wait(1.0)
                self._wake.clear()
                continue
            started = time.monotonic()
            if due:
                wxyz, position = gripper_camera(
                    np.asarray(self._ui._latest.q_measured), self._ui._model
                )
            for session in due:
                self._render(session, wxyz, position)
            self._ui._stopping.wait(max(0.05, 1.0 / CAMERA_FPS - (time.monotonic() - started)))

    def _render(self, session: _Session, wxyz: np.ndarray, position: np.ndarray) -> None:
        try:
            image = session.client.get_render(
                CAMERA_HEIGHT, CAMERA_WIDTH, wxyz=wxyz, position=position,
                fov=GRIPPER_FOV_RAD, timeout=CAMERA_TIMEOUT_S,
            )  # fmt: skip
        except Exception as error:  # a page that cannot render now: later, and say so
            if self._ui.stats is not None:
                self._ui.stats.camera_failures += 1
            session.camera_failures += 1
            wait = min(CAMERA_BACKOFF_MAX_S, 2.0 ** (session.camera_failures - 1))
            session.camera_next = time.monotonic() + wait
            session.panel.show_camera_note(
                f"*No picture from the gripper camera:* this page did not render one within "
                f"{CAMERA_TIMEOUT_S:g} s ({session.camera_failures} tries; its renderer is "
                f"slow, or the machine is busy). Next try in {wait:g} s."
            )
            log_once(f"gripper camera: {type(error).__name__}: {error}")
            return
        session.camera_failures = 0
        session.camera_next = 0.0
        session.panel.show_gripper_image(image)
        if self._ui.stats is not None:
            self._ui.stats.camera_frames += 1
            self._ui.stats.camera_bytes += int(image.nbytes)
