"""The door: the station's public port in a process of its own (see `app.door.process`).

from app.door import DoorProcess
door = DoorProcess(station, host="127.0.0.1", port=8080)
door.start()               # the web tier then serves door.upstream_path (a Unix socket)
"""

from app.door._proxy import Limits
from app.door.client import DoorError, DoorProcess

__all__ = ["DoorError", "DoorProcess", "Limits"]
