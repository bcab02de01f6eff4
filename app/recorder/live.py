"""The recording's channels live, for Foxglove: a WebSocket server on a loopback port.

`LiveServer` serves `app.recorder.channels.CHANNELS` with the Foxglove WebSocket protocol
(foxglove-sdk's server): an engineer opens `ws://127.0.0.1:<port>` in Foxglove and watches
the running station, the same messages the recording holds. It is read-only (it
advertises no services, parameters or client publishing) and asks for no credential, which
is safe only because it never leaves loopback: `app.settings.check_loopback` refuses any
other address. From elsewhere, tunnel: `ssh -L 8765:127.0.0.1:8765 <station>`.

A client that subscribes to the scene or the world is sent them again (`resend_due`), so a
late joiner sees the tank and its contents, not only what moves.
"""

from __future__ import annotations

import threading

import foxglove

from app.recorder.channels import SCENE, WORLD
from app.recorder.files import Channel
from app.settings import check_loopback

DEFAULT_PORT = 8765
"""Foxglove's own default for a WebSocket connection."""


class _Listener(foxglove.ServerListener):
    def __init__(self, due: threading.Event) -> None:
        self._due = due

    def on_subscribe(self, client: object, channel: object) -> None:
        if getattr(channel, "topic", None) in (SCENE, WORLD):
            self._due.set()


class LiveServer:
    """The Foxglove WebSocket server on `host:port` (0: any free port; see `port`)."""

    def __init__(self, channels: tuple[Channel, ...], host: str, port: int) -> None:
        check_loopback(host)
        self._context = foxglove.Context()
        self._channels = {
            c.topic: foxglove.Channel(
                c.topic,
                schema=foxglove.Schema(
                    name=c.schema_name, encoding=c.schema_encoding, data=c.schema_data
                ),
                message_encoding=c.message_encoding,
                context=self._context,
            )
            for c in channels
        }
        self._due = threading.Event()
        self._server = foxglove.start_server(
            name="EMMA station (read-only)",
            host=host,
            port=port,
            context=self._context,
            server_listener=_Listener(self._due),
        )

    @property
    def port(self) -> int:
        return int(self._server.port)

    def write(self, topic: str, log_time_ns: int, data: bytes) -> None:
        """One message to every client subscribed to `topic`."""
        self._channels[topic].log(data, log_time=log_time_ns)

    def resend_due(self) -> bool:
        """Whether a client subscribed to the scene or the world since the last call."""
        due = self._due.is_set()
        self._due.clear()
        return due

    def close(self) -> None:
        self._server.stop()


__all__ = ["DEFAULT_PORT", "LiveServer"]
