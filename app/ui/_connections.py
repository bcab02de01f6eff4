"""A viser server that lets in only the connections its gateway vouches for.

viser listens on a loopback port and checks nobody. `guard` installs a check as viser's
first connection callback, before it sends a connection anything: the connection's
upgrade request must carry a header the gateway set (the live UI's one-time ticket,
`app.ui._admission`; a replay's key, `REPLAY_KEY_HEADER`), else it is closed there, before
any scene message. So a process on this machine that finds viser's port gets nothing.

This reads two private parts of viser 1.x (`ViserServer._websock_server` and its
`_live_connections`); `tests/app/ui/test_ui_server.py` fails if they change.
"""

from __future__ import annotations

import hmac
from collections.abc import Callable
from typing import Any

REPLAY_KEY_ENV = "EMMA_REPLAY_KEY"
"""The environment variable that gives `emma replay` the key its gateway sends (the
station's replays, `app.replays`); unset: the replay lets in any connection."""
REPLAY_PARENT_ENV = "EMMA_REPLAY_PARENT"
"""The station's process id, given to each replay it starts: the replay ends when that
process is its parent no longer (the station is gone, even killed outright)."""
REPLAY_KEY_HEADER = "X-Emma-Replay-Key"
"""The header of a replay's upstream connection that carries its key."""


def guard(
    server: Any,
    admit: Callable[[str | None, int], bool],
    *,
    header: str,
    refusal: str,
    on_refused: Callable[[int], None] | None = None,
) -> None:
    """Close every connection of viser `server` for which `admit(value of header, client
    id)` is False, before it is sent anything (saying `refusal`)."""
    websock = server._websock_server

    async def check(connection: Any) -> None:
        live = websock._live_connections.get(connection.client_id)
        request = getattr(live, "request", None)
        value = None if request is None else request.headers.get(header)
        if admit(value, connection.client_id):
            return
        if on_refused is not None:
            on_refused(connection.client_id)
        if live is not None:
            await live.close(1008, refusal)

    # First of viser's connection callbacks: they run, in order, before any message.
    websock._client_connect_cb.insert(0, check)


def guard_with_key(server: Any, key: str) -> None:
    """Let into viser `server` only the connections that carry `key` in
    `REPLAY_KEY_HEADER` (a replay's gateway)."""
    expected = key.encode()

    def admit(value: str | None, client_id: int) -> bool:
        return value is not None and hmac.compare_digest(value.encode(), expected)

    guard(
        server,
        admit,
        header=REPLAY_KEY_HEADER,
        refusal="open the replay from the station's own address",
    )
