"""The UI's E-STOP button on the door's lane: a press reaches the controller from the door,
before its message is passed on to the UI (which records it, and sends its own)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from app.door._proxy import Request
    from app.door.process import Door

BUTTON_MESSAGE = "GuiUpdateMessage"


class EstopButtonWatch:
    """Reads one browser's websocket messages (binary msgpack, viser's protocol) for a
    press of a button the web tier named as an E-STOP."""

    def __init__(self, door: Door, request: Request, client: str) -> None:
        from app.access.roles import ANONYMOUS

        self._door = door
        headers = {k.decode("latin-1"): v.decode("latin-1") for k, v in request.headers}
        try:
            identity = door.gate.identify(headers)
        except Exception:  # a damaged store never delays a stop
            identity = ANONYMOUS
        self._by = f"{identity.user or 'someone not signed in'} (UI, from {client})"

    def __call__(self, opcode: int, data: bytes) -> None:
        if opcode != 0x2 or not self._door.estop_buttons or b"GuiUpdate" not in data:
            return
        import msgspec

        try:
            message = msgspec.msgpack.decode(data)
        except msgspec.DecodeError:
            return
        if (
            isinstance(message, dict)
            and message.get("type") == BUTTON_MESSAGE
            and message.get("uuid") in self._door.estop_buttons
        ):
            self._door.stats["ui_estops"] += 1
            self._door._send_estop("UI button", self._by)
