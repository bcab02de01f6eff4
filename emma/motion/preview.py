"""What a command would do, before anything moves: the preview of a robotic target.

    preview = preview_target(ik, limiter, q11=state.q11_commanded, target_ft=(25, 3, 12),
                             tcp_speed_ft_s=0.75, tcp_acceleration_ft_s2=0.5)
    preview.distance_ft, preview.duration_s, preview.largest_joint, preview.largest_motion_rad

The path is the one the controller would plan (`emma.motion.paths.plan_path` from the same
state); the duration is estimated along its waypoints the way the follower times it: on
each stretch the TCP goes no faster than its speed limit (times the speed scale) and than
every joint's velocity limit allows, speeding up and slowing down at the path
acceleration the follower uses, from rest to rest. The joint figures are each independent
joint's range along the path. Nothing here touches the controller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from emma.arm.spec import INDEPENDENT_JOINT_NAMES, INDEPENDENT_OF_JOINT, N_POSITIONING
from emma.motion.paths import plan_path

if TYPE_CHECKING:
    from emma.ik.table_ik import TableIK
    from emma.motion.limiter import Limiter

_PROFILE_MARGIN = 0.9
"""The fraction of the limit-derived speed the follower's profile uses."""
_SAMPLE_FT = 0.02
"""Spacing of the samples the duration is estimated on (ft)..."""
_MAX_SAMPLES = 4000
"""...at most this many (a longer path is sampled more coarsely)."""
_FOLLOWER_SPACING_FT = 0.015
"""The follower's sample spacing (`emma.motion.follower._MAX_SPACING_FT`)."""


@dataclass(frozen=True, eq=False)
class PlanPreview:
    """A robotic target's path and figures (ft, s, rad).

    target_ft, end_ft: (3,) the target and where the path ends (the nearest reachable point
    when the target is out of reach); reaches_target. path_ft: (M, 3) the path's waypoints.
    length_ft: TCP travel along the path; distance_ft: straight from the TCP to the end.
    duration_s: the estimated time from rest to rest. joint_start, joint_min, joint_max:
    (11,) each independent joint at the start and its range along the path.
    largest_joint: the name of the joint that moves most, largest_motion_rad how much.
    """

    target_ft: np.ndarray
    end_ft: np.ndarray
    reaches_target: bool
    path_ft: np.ndarray
    length_ft: float
    distance_ft: float
    duration_s: float
    joint_start: np.ndarray
    joint_min: np.ndarray
    joint_max: np.ndarray
    largest_joint: str
    largest_motion_rad: float


def preview_target(
    ik: TableIK,
    limiter: Limiter,
    *,
    q11: np.ndarray,
    target_ft: np.ndarray,
    tcp_speed_ft_s: float,
    tcp_acceleration_ft_s2: float,
    speed_scale: float = 1.0,
) -> PlanPreview:
    """The path the controller would plan from `q11` (11,) rad to `target_ft` (3,) ft, with
    its length, straight distance, estimated duration and joint motion."""
    q20 = np.asarray(q11, dtype=float)[list(INDEPENDENT_OF_JOINT)]
    path = plan_path(ik, q20, np.asarray(target_ft, dtype=float))
    # Dense samples: the follower meets the path's bends (a blend out of a start pose, a
    # corner) at its own fine spacing, and so must the estimate.
    count = int(min(max(math.ceil(path.length_ft / _SAMPLE_FT), 8), _MAX_SAMPLES)) + 1
    s = np.linspace(0.0, path.length_ft, count)
    q_path = ik.model.reduce(np.asarray(path.q_at(s)), atol=np.inf)
    q_path[0] = np.asarray(q11, dtype=float)
    start = np.asarray(ik.model.tcp(q20), dtype=float)
    low, high = q_path.min(axis=0), q_path.max(axis=0)
    motion = high - low
    largest = int(np.argmax(motion))
    duration = path_duration_s(
        s,
        q_path[:, :N_POSITIONING],
        v_max=np.asarray(limiter.velocity_limits[:N_POSITIONING]),
        a_max=np.asarray(limiter.acceleration_limits[:N_POSITIONING]),
        tcp_speed_ft_s=tcp_speed_ft_s * speed_scale,
        tcp_acceleration_ft_s2=tcp_acceleration_ft_s2,
        dt=limiter.dt,
    )
    return PlanPreview(
        target_ft=np.asarray(target_ft, dtype=float),
        end_ft=np.asarray(path.end_ft, dtype=float),
        reaches_target=bool(path.reaches_target),
        path_ft=np.asarray(path.waypoints_ft, dtype=float),
        length_ft=float(path.length_ft),
        distance_ft=float(np.linalg.norm(np.asarray(path.end_ft) - start)),
        duration_s=duration,
        joint_start=q_path[0].copy(),
        joint_min=low,
        joint_max=high,
        largest_joint=INDEPENDENT_JOINT_NAMES[largest],
        largest_motion_rad=float(motion[largest]),
    )


def path_duration_s(
    s: np.ndarray,
    q: np.ndarray,
    *,
    v_max: np.ndarray,
    a_max: np.ndarray,
    tcp_speed_ft_s: float,
    tcp_acceleration_ft_s2: float,
    dt: float = 0.02,
) -> float:
    """Time to travel samples `s` (M,) ft with joints `q` (M, J) rad, from rest to rest.

    On each stretch the speed is capped by the TCP limit, by every joint's velocity limit
    (|dq/ds| sdot <= margin v) and by the bends it turns through (the change of slope met
    over two of the follower's samples, |d2q/ds2| 2 spacing sdot <= margin a dt, dt the
    tick); the path acceleration is the follower's (half the
    least a / |dq/ds| over the path, at most the TCP's); speeds come from a forward and a
    backward pass (a trapezoid per stretch).
    """
    if len(s) < 2 or s[-1] <= 0:
        return 0.0
    ds = np.diff(s)
    keep = ds > 1e-12
    ds, dq = ds[keep], np.abs(np.diff(q, axis=0))[keep]
    slope = dq / ds[:, None]  # |dq/ds| rad/ft
    # |d2q/ds2| at each stretch (the bend the joints turn through, rad/ft²).
    signed = np.diff(q, axis=0)[keep] / ds[:, None]
    bend = np.zeros_like(slope)
    if len(ds) > 1:
        mid = 0.5 * (ds[1:] + ds[:-1])
        change = np.abs(np.diff(signed, axis=0)) / mid[:, None]
        bend[1:] = change
        bend[:-1] = np.maximum(bend[:-1], change)
    # The follower samples the path one full-speed tick apart and bounds the change of
    # slope it meets over two samples by what one tick's acceleration can turn.
    spacing = min(_FOLLOWER_SPACING_FT, tcp_speed_ft_s * dt)
    with np.errstate(divide="ignore", invalid="ignore"):
        joint_cap = np.nanmin(_PROFILE_MARGIN * v_max / slope, axis=1)
        bend_cap = np.nanmin(_PROFILE_MARGIN * a_max * dt / (bend * 2.0 * spacing), axis=1)
        brake = float(np.nanmin(a_max / slope))
    cap = np.minimum(np.nan_to_num(joint_cap, nan=np.inf, posinf=np.inf), tcp_speed_ft_s)
    cap = np.minimum(cap, np.nan_to_num(bend_cap, nan=np.inf, posinf=np.inf))
    follower_brake = 0.5 * brake if math.isfinite(brake) else math.inf
    accel = float(min(tcp_acceleration_ft_s2, max(follower_brake, 0.05)))
    # Speeds at the stretches' ends: 0 at both ends of the path, each end below the caps
    # of the stretches on either side.
    n = len(ds)
    v = np.empty(n + 1)
    v[0] = 0.0
    for i in range(n):
        reach = math.sqrt(v[i] ** 2 + 2 * accel * ds[i])
        v[i + 1] = min(cap[i], cap[i + 1] if i + 1 < n else 0.0, reach)
    v[n] = 0.0
    for i in range(n - 1, -1, -1):
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + 2 * accel * ds[i]))
    total = 0.0
    for i in range(n):
        total += _stretch_time(ds[i], v[i], v[i + 1], cap[i], accel)
    return float(total)


def _stretch_time(d: float, v0: float, v1: float, cap: float, a: float) -> float:
    """Time over `d` ft from `v0` to `v1` ft/s, at most `cap`, accelerating at `a`."""
    # The peak speed of a triangle, cut to the cap (a trapezoid).
    peak = min(cap, math.sqrt(max((2 * a * d + v0**2 + v1**2) / 2.0, 0.0)))
    if peak <= 0:
        return 0.0
    up = max(peak - v0, 0.0) / a
    down = max(peak - v1, 0.0) / a
    d_up = (peak**2 - v0**2) / (2 * a) if peak > v0 else 0.0
    d_down = (peak**2 - v1**2) / (2 * a) if peak > v1 else 0.0
    cruise = max(d - d_up - d_down, 0.0) / peak
    return up + down + cruise


__all__ = ["PlanPreview", "path_duration_s", "preview_target"]
