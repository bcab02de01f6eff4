"""The operator's 3-D station UI in viser: scene, GUI, one operator at a time.

    from app.ui import start_ui
    ui = start_ui(station, host="127.0.0.1", port=8080)   # station: app.station.Station
    ui.port                                                # the port viser bound
    ui.stop()

The UI holds no robot logic: it drives the station's controller, tables and job runner,
the same objects as the REST API.
"""

from app.ui._server import StationUi, UiStats, start_ui

__all__ = ["StationUi", "UiStats", "start_ui"]
