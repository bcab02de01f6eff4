"""What the API answers. Feet and degrees, the unit in every field name."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field


class Response(BaseModel):
    model_config = ConfigDict(frozen=True)


class ControllerHealthOut(Response):
    status: Literal["not started", "starting", "running", "lost", "restarting", "stopped"] = Field(
        description="starting: compiling kernels; lost: the process died or hung."
    )
    backend: Literal["process", "thread"]
    pid: int | None
    restarts: int = Field(description="Restarts after a loss since the station started.")
    last_loss: str | None = Field(description="What happened at the last loss.")
    warm_up_s: float | None = Field(description="The controller's kernel compile or load time.")
    error: str | None = Field(description="Why the controller could not start, if it could not.")
    priority: str | None = Field(description="How the tick thread is scheduled.")


class HealthOut(Response):
    status: Literal["starting", "ready", "degraded", "stopping"] = Field(
        description=(
            "starting: kernels compiling (motion commands answer 503); ready; degraded: "
            "something in `problems` (the controller lost and restarting latched, the "
            "audit trail unable to record, the door down); stopping."
        )
    )
    problems: list[str] = Field(
        default_factory=list, description="What keeps the station from working fully, in words."
    )
    version: str
    controller_running: bool
    controller: ControllerHealthOut
    web_warm_up_s: float | None = Field(description="The web tier's kernel compile time.")
    active_table: str
    jobs_running: int
    ui_url: str | None = Field(description="The viser 3-D UI, when it runs.")
    drive: str = Field(description="Which drives the station commands, in words.")
    drive_state: DriveOut | None = Field(
        default=None, description="What the drives said on the last tick."
    )


class JointOut(Response):
    name: str
    lower_deg: float
    upper_deg: float
    velocity_limit_deg_s: float
    acceleration_limit_deg_s2: float


class TankOut(Response):
    radius_ft: float
    wall_height_ft: float
    dome_apex_ft: float
    riser_radius_ft: float
    riser_top_ft: float
    obstacles: list[dict[str, Any]]


class RobotOut(Response):
    model_hash: str
    joint_names: list[str] = Field(description="The 20 joints, in the order used everywhere.")
    independent_joint_names: list[str] = Field(description="The 11 commanded joints.")
    joints: list[JointOut] = Field(description="Limits of the 20 joints.")
    independent_joints: list[JointOut] = Field(description="Limits of the 11 joints.")
    link_names: list[str]
    link_lengths_ft: list[float]
    link_radii_ft: list[float]
    z_top_ft: float
    tank_clearance_ft: float
    self_clearance_ft: float
    tank: TankOut
    config: dict[str, Any] = Field(description="The whole model configuration (ft, rad).")


class PointOut(Response):
    x_ft: float
    y_ft: float
    z_ft: float


class ClearanceOut(Response):
    tank_ft: float | None
    self_ft: float | None


class TaskOut(Response):
    kind: Literal["sweep"]
    status: Literal["approaching", "running", "pausing", "paused", "finished", "ended"] = Field(
        description="approaching its first point, running, pausing (slowing down along its "
        "path), paused (at rest on it), finished, or ended (stopped, cancelled, given up, "
        "replaced: see note)."
    )
    progress_ft: float = Field(description="Along the task itself (after the approach).")
    length_ft: float
    approach_ft: float = Field(description="Length of the approach to its first point.")
    note: str | None = Field(description="Why it ended.")


class ServoOut(Response):
    jog: int = Field(description="The jog's number since the controller started.")
    frame: Literal["tank", "tool", "cylindrical"]
    active: bool = Field(description="The jog runs (moving, or held by a fresh command).")
    commanded_ft_s: list[float] = Field(
        description="The operator's velocity in the tank frame (zeros once let go)."
    )
    velocity_ft_s: list[float] = Field(description="The TCP velocity the jog gives now.")
    speed_ft_s: float
    gripper_deg_s: float
    start_ft: PointOut
    tcp_ft: PointOut = Field(description="Where the jog's TCP is now (commanded).")
    travelled_ft: float
    messages: int
    held: str | None = Field(
        description="What slows or stops it: the edge of the workspace, the tank, an "
        "object, a seam, a joint limit; null while it moves freely."
    )
    ended: str | None = Field(description="Why it ended (null while it runs).")
    duration_s: float | None = Field(description="How long it ran (once it has ended).")


class DriveOut(Response):
    kind: Literal["sim", "opcua"] = Field(
        description="sim: the simulated drives in the controller process; opcua: the drive "
        "controller over OPC UA."
    )
    status: Literal["ok", "link lost", "faulted", "stopped by the drives", "disabled"] = Field(
        description="ok: enabled and following; link lost; faulted (a drive's fault word); "
        "stopped by the drives (their own watchdog); disabled (the station holds them off, "
        "after a stop, until a reset)."
    )
    link: str = Field(description="'up', or 'lost: <why>'.")
    round_trip_ms: float | None = Field(
        description="The last setpoint-to-feedback round trip (null on sim)."
    )
    enabled: bool
    brakes: bool = Field(description="A holding brake is engaged.")
    counter: int = Field(description="The drive controller's heartbeat counter.")
    clock_s: float = Field(description="The drive controller's own clock.")
    faults: dict[str, str] = Field(description="Each faulted drive's joint and its fault.")
    stopped_why: str | None = Field(
        description="Why the drive controller stopped the arm by itself, or null."
    )
    following_error_deg: list[float] = Field(
        description="The 20 joints' measured minus commanded angles (the setpoint that the "
        "feedback acknowledges)."
    )


class StateOut(Response):
    tick: int
    time_s: float = Field(description="Controller clock (s).")
    mode: Literal["robotic", "teleop", "stopped"]
    angles_deg: list[float] = Field(description="The 20 measured angles (deg).")
    measured_deg: list[float] = Field(
        description="The 20 measured angles (deg), as the drives report them (= angles_deg)."
    )
    commanded_deg: list[float] = Field(description="The 20 commanded angles (deg).")
    velocities_deg_s: list[float] = Field(description="The 20 commanded velocities.")
    measured_velocities_deg_s: list[float] = Field(description="The 20 measured velocities.")
    joint_targets_deg: dict[str, float] = Field(
        description="Targets of the 11 independent joints (teleop; else the commanded ones)."
    )
    tcp_ft: PointOut = Field(description="Measured TCP.")
    tcp_commanded_ft: PointOut | None
    target_ft: PointOut | None = Field(description="The robotic target, if any.")
    ik_error_ft: float | None
    speed_scale: float
    active_limits: list[str] = Field(description="Limits that shaped the latest tick.")
    stop_reasons: list[str] = Field(description="Why the arm is stopping or held.")
    estop: bool = Field(description="The software e-stop is latched.")
    estop_received_s: float | None = Field(
        description="Controller clock time at which the latched e-stop's request arrived."
    )
    fault: str | None
    at_rest: bool = Field(
        description="Arrived or stopped: no commanded motion, the joints still, and nothing "
        "being planned (a target just sent is not at rest while its path is planned)."
    )
    planning: str | None = Field(
        default=None, description="A robotic target or task being planned now, or null."
    )
    clearance: ClearanceOut
    path_length_ft: float | None
    path_progress_ft: float | None
    following_error_deg: float
    rejected: str | None = Field(description="The last refused command and why.")
    operator: str | None = Field(description="The browser that holds control, if any.")
    active_table: str
    tick_period_ms: float = Field(description="Controller time since the previous tick.")
    late_ticks: int = Field(description="Ticks since start later than late_tick_ms.")
    missed_ticks: int = Field(description="Tick slots skipped since start (the loop was late).")
    worst_tick_ms: float = Field(description="Longest tick computing time since start.")
    worst_period_ms: float = Field(description="Longest time between two ticks since start.")
    task: TaskOut | None = Field(
        default=None, description="The task in robotic mode (a sweep), running or the last."
    )
    drive: DriveOut | None = Field(
        default=None, description="What the drives said on this tick (null before their first)."
    )
    servo: ServoOut | None = Field(
        default=None, description="Robotic mode's servo jog, running or the last one."
    )


class SpreadOut(Response):
    p50: float | None
    p99: float | None
    max: float | None


class TimingOut(Response):
    since_tick: int
    ticks: int = Field(description="Ticks in the window (the last minute at most).")
    first_tick: int | None
    last_tick: int | None
    nominal_period_ms: float
    late_tick_ms: float
    period_ms: SpreadOut = Field(description="Time between consecutive ticks.")
    duration_ms: SpreadOut = Field(description="Computing time of a tick.")
    late_ticks: int = Field(description="Ticks in the window later than late_tick_ms.")
    missed_ticks: int = Field(description="Tick slots skipped in the window.")
    periods_ms: list[float] | None = Field(
        default=None, description="Every period in the window, oldest first (with samples)."
    )
    durations_ms: list[float] | None = Field(
        default=None, description="Every computing time in the window (with samples)."
    )


class IKOut(Response):
    angles_deg: list[list[float]] = Field(description="(N, 20) joint angles (deg).")
    raw_angles_deg: list[list[float]] | None = Field(
        default=None, description="(N, 20) before refinement, when asked (include_raw)."
    )
    error_ft: list[float | None] = Field(description="TCP distance to each point (ft).")
    ok: list[bool]
    reason: list[str] = Field(description='"" when ok, else why not.')
    nearest_ft: list[list[float]] = Field(description="Nearest reachable point (N, 3).")
    partial: list[bool] = Field(description="The cell had corners that are not reached.")
    extrapolated: list[bool] = Field(
        description="The point lies beyond the table's reached cells and was answered by "
        "continuation from their nearest point (ok where legal and exact).",
    )
    hull_distance_ft: list[float] = Field(
        description="Distance of each point from the table's reached cells (0 inside).",
    )


class TableOut(Response):
    name: str
    source: Literal["committed", "trained"]
    active: bool
    grid: dict[str, Any] | None
    stats: dict[str, Any] | None
    error: str | None = Field(default=None, description="Why the file cannot be used.")
    plot_url: str
    url: str


class TableDetailOut(TableOut):
    meta: dict[str, Any] | None


class ActiveTableOut(Response):
    name: str
    url: str


class JobLinks(Response):
    self: str
    events: str
    cancel: str
    table: str | None


class TrainingJobOut(Response):
    id: str
    name: str
    status: Literal["queued", "running", "succeeded", "failed", "cancelled", "interrupted"]
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    progress: dict[str, Any] | None = Field(description="The trainer's latest progress.")
    fraction: float | None = Field(
        description="Share of the grid's nodes reached so far (0..1); 1 once succeeded."
    )
    table: str | None = Field(description="The table written, once succeeded.")
    error: str | None
    cancel_requested: bool
    request: dict[str, Any] = Field(description="The job as requested.")
    links: JobLinks


class TrainingJobListOut(Response):
    jobs: list[TrainingJobOut]


class MeOut(Response):
    user: str | None = Field(description="null when not signed in.")
    role: Literal["viewer", "operator", "engineer", "admin"] | None
    via: Literal["session", "token", "anonymous", "cli"]
    allowed: list[str] = Field(description="The actions this identity may take.")


class AuditRecordOut(Response):
    seq: int
    at: str = Field(description="ISO 8601, UTC.")
    user: str | None
    role: str | None
    client: str | None = Field(description="A browser (browser-N) or a token (token-ID).")
    source: str = Field(description="ui, rest, cli or station.")
    kind: str
    params: dict[str, Any]
    outcome: Literal["requested", "accepted", "refused"] = Field(
        description=(
            "requested: stored before the command ran (written ahead); accepted or "
            "refused: its outcome, `params.request` naming the request's seq."
        )
    )
    reason: str | None
    prev: str
    hash: str


class AuditListOut(Response):
    records: list[AuditRecordOut]


class RecordingOut(Response):
    name: str = Field(description="The file's name: emma-<its UTC start>.mcap.")
    bytes: int
    start: datetime | None = Field(description="Its first message's time; null if none.")
    end: datetime | None = Field(description="Its last message's time; null if none.")
    messages: int
    states: int = Field(description="The controller states it holds (50 a second).")
    complete: bool = Field(
        description="Closed cleanly (its summary and indexes written). False: the file "
        "being written, or one whose recorder was killed (it reads to its last chunk)."
    )
    url: str = Field(description="Where to download it.")


class RecordingListOut(Response):
    files: list[RecordingOut] = Field(description="Oldest first.")
    total_bytes: int = Field(description="The recordings' size together.")
    cap_bytes: int = Field(
        description="The recordings' cap (EMMA_RECORDING_MAX_GB): past it the oldest files "
        "are removed."
    )


class JointMotionOut(Response):
    name: str
    start_deg: float
    min_deg: float
    max_deg: float


class PlanOut(Response):
    target_ft: PointOut
    end_ft: PointOut = Field(description="Where the path ends (the nearest reachable point).")
    reaches_target: bool
    path_ft: list[list[float]] = Field(description="(M, 3) waypoints of the path (ft).")
    length_ft: float = Field(description="TCP travel along the path.")
    distance_ft: float = Field(description="Straight from the TCP to the end.")
    duration_s: float = Field(description="Estimated, from rest to rest, at the speed scale.")
    joints: list[JointMotionOut] = Field(description="Each independent joint along the path.")
    largest_joint: str
    largest_motion_deg: float


class CylinderOut(Response):
    kind: Literal["cylinder"] = "cylinder"
    name: str
    start_ft: list[float] = Field(description="One end of its axis (x, y, z).")
    end_ft: list[float] = Field(description="The other end of its axis.")
    radius_ft: float


class BoxOut(Response):
    kind: Literal["box"] = "box"
    name: str
    center_ft: list[float]
    size_ft: list[float] = Field(description="Sizes along its own axes (x, y, z).")
    yaw_deg: float = Field(description="Turned about z.")


class WasteOut(Response):
    origin_ft: list[float] = Field(description="(x, y) of the height map's first node.")
    spacing_ft: float
    shape: list[int] = Field(description="(ny, nx) nodes.")
    min_ft: float
    max_ft: float
    source: str = Field(description="'grid', or the scanned file's name.")
    sha256: str


class WorldOut(Response):
    name: str
    revision: int
    hash: str = Field(
        description="SHA-256 of the geometry; a table records the one it was trained in."
    )
    description: str
    objects: list[Annotated[CylinderOut | BoxOut, Field(discriminator="kind")]]
    waste: WasteOut | None = Field(description="The waste surface (None: none).")
    active_table_fits: bool = Field(description="The active table was trained in this world.")


class WorldRevisionOut(Response):
    name: str
    revision: int
    hash: str


class TableImpactOut(Response):
    name: str = Field(description="The active table.")
    fits: bool = Field(
        description="It was trained in the edited world (an undo); else robotic mode and "
        "the IK routes are refused until a table trained for it is activated."
    )
    nodes_reached: int
    nodes_invalidated: int = Field(
        description="Reached nodes the change makes unusable (an arm link too near the "
        "new contents, or a target inside their keep-out)."
    )
    share: float = Field(description="nodes_invalidated / nodes_reached.")


class WorldChangeOut(Response):
    object: Annotated[CylinderOut | BoxOut, Field(discriminator="kind")] | None = Field(
        description="The object as it is now (None after a removal)."
    )
    created: bool
    world: WorldRevisionOut
    table: TableImpactOut
    saved_to: str = Field(
        description="The edited world's file: `emma serve --world` it to start on it again."
    )


class SweepOut(Response):
    region_ft: list[float] = Field(description="(x_min, x_max, y_min, y_max).")
    spacing_ft: float = Field(description="The lines' spacing (at most the one asked for).")
    standoff_ft: float
    lines: int
    points: int
    length_ft: float
    duration_s: float = Field(description="Estimated at the TCP speed limit.")
    coverage: float = Field(description="Share of the region within half a spacing of a line.")
    skipped_ft: float = Field(description="Raster line left out: the table cannot serve it.")
    gripper_down_deg: list[float] = Field(
        description="The gripper's angle from straight down along the path: median, largest "
        "(a table trained with the 'sweep' profile points it down where the arm allows)."
    )
    path_ft: list[list[float]] = Field(description="The TCP's points, in order (x, y, z).")
