"""Errors of the station (tables, jobs, control), each with the HTTP status the API maps it to.

Robot errors (`emma.EmmaError`) come from the core; these describe the station's own rules.
The messages say what was wrong and what is allowed: the API sends them as the `detail` of
an RFC 9457 problem.
"""

from __future__ import annotations

from typing import ClassVar


class StationError(Exception):
    """Base of the station's named errors. `status` is the HTTP status, `slug` the type."""

    status: ClassVar[int] = 400
    slug: ClassVar[str] = "station-error"
    title: ClassVar[str] = "Station error"
    headers: ClassVar[dict[str, str]] = {}


class ApiKeyMissingError(StationError):
    """A write route called without `X-API-Key` while the station has a key."""

    status = 401
    slug = "api-key-required"
    title = "API key required"
    headers: ClassVar[dict[str, str]] = {"WWW-Authenticate": 'APIKey header="X-API-Key"'}


class ApiKeyInvalidError(StationError):
    """A write route called with the wrong `X-API-Key`."""

    status = 403
    slug = "api-key-invalid"
    title = "API key invalid"


class InvalidTableNameError(StationError, ValueError):
    """A table name with a path, a dot or a character outside [A-Za-z0-9_-]."""

    status = 422
    slug = "invalid-table-name"
    title = "Invalid table name"


class UnknownTableError(StationError, LookupError):
    """No table of that name in the committed tables or the data folder."""

    status = 404
    slug = "unknown-table"
    title = "Unknown table"


class TableNameTakenError(StationError):
    """A table (or a job that will write one) of that name exists already."""

    status = 409
    slug = "table-name-taken"
    title = "Table name taken"


class NotStoppedError(StationError):
    """An action (activating a table) that needs the arm stopped and at rest."""

    status = 409
    slug = "arm-not-stopped"
    title = "Arm not stopped"


class ControlNeededError(StationError):
    """A page's jog pad jogs while its page does not hold control."""

    status = 409
    slug = "control-needed"
    title = "Take control first"


class OperatorHoldsControlError(StationError):
    """A REST motion command while a browser operator holds control."""

    status = 409
    slug = "operator-holds-control"
    title = "A browser operator holds control"


class UnknownJobError(StationError, LookupError):
    """No training job with that id."""

    status = 404
    slug = "unknown-job"
    title = "Unknown training job"


class JobQueueFullError(StationError):
    """Every running slot is busy and the queue of waiting jobs is full."""

    status = 409
    slug = "job-queue-full"
    title = "Job queue full"


class JobFinishedError(StationError):
    """Cancelling a job that has already finished."""

    status = 409
    slug = "job-finished"
    title = "Job already finished"


class GridTooLargeError(StationError, ValueError):
    """A training grid with more nodes than the station allows."""

    status = 422
    slug = "grid-too-large"
    title = "Grid too large"


class InvalidJobError(StationError, ValueError):
    """A training request the trainer cannot run (bad grid, profile or settings)."""

    status = 422
    slug = "invalid-training-job"
    title = "Invalid training job"


class DataFolderInUseError(StationError):
    """Another running station uses the same data folder (job records, trained tables)."""

    status = 409
    slug = "data-folder-in-use"
    title = "Data folder in use"


class ControllerUnavailableError(StationError):
    """A command while the controller process is starting, lost or restarting."""

    status = 503
    slug = "controller-unavailable"
    title = "Controller unavailable"
    headers: ClassVar[dict[str, str]] = {"Retry-After": "1"}


class SignInRequiredError(StationError):
    """A request that needs a signed-in user (a session or a bearer token) and has none."""

    status = 401
    slug = "sign-in-required"
    title = "Sign-in required"
    headers: ClassVar[dict[str, str]] = {"WWW-Authenticate": 'Bearer realm="emma"'}


class AccessDeniedError(StationError):
    """A signed-in user whose role does not allow the action."""

    status = 403
    slug = "access-denied"
    title = "Access denied"


class RequestRefusedError(StationError):
    """A request refused before it is served: a foreign Origin, a Host not allowed."""

    status = 403
    slug = "request-refused"
    title = "Request refused"


class UserError(StationError, ValueError):
    """A user name, role or password that is not allowed, or a user that does not exist."""

    status = 422
    slug = "invalid-user"
    title = "Invalid user"


class ControlNotHeldError(StationError):
    """A browser's command while it does not hold control."""

    status = 409
    slug = "control-not-held"
    title = "Control not held"


class ControlRequestError(StationError):
    """A request for control (take, ask, release, decline) that the control rule refused."""

    status = 409
    slug = "control-request-refused"
    title = "Control request refused"


class DamagedStoreError(StationError):
    """A SQLite store of the station that cannot be read (the message says the way out)."""

    status = 500
    slug = "damaged-store"
    title = "Damaged store"


class UnknownObjectError(StationError, LookupError):
    """No object of that name in the world model."""

    status = 404
    slug = "unknown-object"
    title = "Unknown object"


class TableNotForWorldError(StationError):
    """The active table was trained for another world (the world was edited since)."""

    status = 409
    slug = "table-not-for-world"
    title = "Active table trained for another world"


class WorldEditRefusedError(StationError):
    """A world edit the station refuses: the object would overlap the arm where it stands,
    or the world would not fit the tank."""

    status = 409
    slug = "world-edit-refused"
    title = "World edit refused"


class InvalidObjectNameError(StationError, ValueError):
    """An object name outside the world file's pattern."""

    status = 422
    slug = "invalid-object-name"
    title = "Invalid object name"


class WorkBusyError(StationError):
    """Heavy work (a sign-in's hash, a picture, bulk IK, planning) refused because its
    lane of workers is full: try again after `retry_after_s`."""

    status = 429
    slug = "busy"
    title = "Too busy: try again shortly"

    def __init__(self, message: str, *, retry_after_s: float = 1.0) -> None:
        super().__init__(message)
        self.retry_after_s = float(retry_after_s)


class WorkTimeoutError(StationError):
    """Heavy work that took longer than its lane's limit (its worker was replaced)."""

    status = 503
    slug = "work-timed-out"
    title = "Work timed out"
    headers: ClassVar[dict[str, str]] = {"Retry-After": "1"}


class WorkUnavailableError(StationError):
    """Heavy work while its workers are not running (starting, shutting down, lost)."""

    status = 503
    slug = "work-unavailable"
    title = "Workers unavailable"
    headers: ClassVar[dict[str, str]] = {"Retry-After": "1"}


class SignInThrottledError(StationError):
    """Too many failed sign-ins for a user or from a client: wait `retry_after_s`."""

    status = 429
    slug = "sign-in-throttled"
    title = "Too many sign-in attempts"

    def __init__(self, message: str, *, retry_after_s: float) -> None:
        super().__init__(message)
        self.retry_after_s = float(retry_after_s)
        self.unreported: int | None = None
        """To be recorded now, with this many earlier refusals not recorded (else None)."""


class InvalidRecordingNameError(StationError, ValueError):
    """A recording's name that is not a recording's file name (a path, anything else)."""

    status = 422
    slug = "invalid-recording-name"
    title = "Invalid recording name"


class UnknownRecordingError(StationError, LookupError):
    """No recording of that name in the recordings folder (never one, or removed)."""

    status = 404
    slug = "unknown-recording"
    title = "Unknown recording"


class TooManyReplaysError(StationError):
    """A replay asked for while the station runs as many replays as it may at once."""

    status = 503
    slug = "too-many-replays"
    title = "Too many replays"
    headers: ClassVar[dict[str, str]] = {"Retry-After": "60"}


class ReplayStartError(StationError):
    """A replay whose process did not start (the file holds no state, it is not a
    recording, the process ended or said nothing in time), or the station is stopping."""

    status = 500
    slug = "replay-failed"
    title = "Replay failed"


class DiskFullError(StationError):
    """The station's disk (its data folder) is full: what needed it was not done."""

    status = 503
    slug = "disk-full"
    title = "Disk full"
    headers: ClassVar[dict[str, str]] = {"Retry-After": "10"}
