"""The operator's 3-D station UI in viser: scene, GUI, one operator at a time.

    from app.ui import start_ui
    ui = start_ui(station, host="127.0.0.1", port=8080)   # station: app.station.Station
    ui.port                                                # the port viser bound
    ui.stop()

The UI holds no robot logic: it drives the station's controller, tables and job runner,
the same objects as the REST API.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from app.ui._server import StationUi, UiStats, start_ui

__all__ = ["StationUi", "UiStats", "start_ui"]


def __getattr__(name: str) -> Any:
    # The server (and the command path under it) loads on first use, not with the package:
    # the replay (`app.replay`) draws with `app.ui._scene` and must not load what commands.
    if name in __all__:
        from app.ui import _server

        return getattr(_server, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
