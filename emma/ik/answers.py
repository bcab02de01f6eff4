"""What the table IK answers, and its defaults: `IKResult`, its reasons and cell notes, and
the raw batch (`_Raw`) that the kernels and the numpy steps fill.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from emma.arm.spec import FIRST_JOINT_OF_INDEPENDENT, N_JOINTS, N_POSITIONING
from emma.ik._ik_kernels import (
    R_OK,
    R_PARTIAL,
    R_SEAM,
    R_TOLERANCE,
    STATUS_EXTRAPOLATED,
    STATUS_PARTIAL,
    STATUS_SEAM,
)

OUT_OF_WORKSPACE = "out of workspace"
"""Reason: the target lies outside the table's reached cells (q is for `nearest_ft`)."""
NOT_LEGAL = "not legal"
"""Reason: the configuration breaks a joint limit or a clearance (raw query)."""
REFINEMENT_NOT_LEGAL = "refinement not legal"
"""Reason: the raw configuration is legal but the refined one is not."""
PARTIAL_CELL = "partial cell"
"""Reason: a cell with unreached corners gave a configuration beyond the tolerance."""
ABOVE_TOLERANCE = "error above tolerance"
"""Reason: the TCP error is beyond the tolerance."""
SEAM_CELL = "seam cell: one branch"
"""Reason: a seam cell, interpolated over one branch's corners, gave a configuration beyond
the tolerance; also the `cell_note` of every target in a seam cell."""

REASONS = (
    "",
    OUT_OF_WORKSPACE,
    NOT_LEGAL,
    REFINEMENT_NOT_LEGAL,
    PARTIAL_CELL,
    ABOVE_TOLERANCE,
    SEAM_CELL,
)
"""Every reason string `IKResult.reason` can hold ("" when ok), indexed by the R_* codes."""

EXTRAPOLATED = "extrapolated"
"""`cell_note` of a target beyond the reached cells answered exactly from their edge."""

SLIDE_DAMPING = (1e-2, 3e-3)
"""Relative damping of the first two marches of the nearest-point search
(`_ik_kernels.extend_kernel`; the third has the refinement's): the first moves near the
singular configurations at the edge of reach, the second closes in (chosen on the
nearest points of bench/ik.py --workspace: 1e-2 alone left them 0.6 in off at most)."""


CELL_NOTES = ("", PARTIAL_CELL, OUT_OF_WORKSPACE, SEAM_CELL, EXTRAPOLATED)
"""`IKResult.cell_note` by status: how the target's cell was interpolated."""

EDGE_MARGIN_FT = 0.003
"""Beyond the reached cells the continuation holds chain points this far beyond the legal
tank clearance (ft), not the trainer's margin: the workspace edge is the legal one."""

EDGE_LAYERS = 6
"""Rounds of the edge layer (`TableIK._edge_layer`): each fills the unreached nodes next to
the filled ones."""

SEAM_DEG = 30.0
"""Corners of a cell further apart than this in one joint lie on different branches (deg;
`emma.training.trainer` takes a step this large for a seam between branches too)."""

DEFAULT_TOLERANCE_FT = 1.0 / 12.0


@dataclass(frozen=True, eq=False)
class IKResult:
    """IK answers for a batch of targets `(...)`.

    q: `(..., 20)` rad, refined when asked, else raw; for an out-of-workspace target the
    configuration for `nearest_ft`. error_ft: `(...)` TCP distance to the target (ft).
    nearest_ft: `(..., 3)` nearest reachable point (the target itself when reachable).
    raw_q: `(..., 20)` the interpolated configuration (beyond the reached cells: at the
    nearest point of their hull). refined: whether `q` is refined.
    code: `(...)` int8 index into `REASONS`; status: `(...)` int8 where the target lies
    (`emma.ik._ik_kernels` STATUS_FULL, STATUS_PARTIAL, STATUS_OUTSIDE, STATUS_SEAM, and
    `STATUS_EXTRAPOLATED`). `ok`, `reason`, `partial`, `seam`, `extrapolated` and
    `cell_note` read them. hull_distance_ft: `(...)` the target's distance from the
    reached cells (0 inside; ft).
    """

    q: np.ndarray
    error_ft: np.ndarray
    nearest_ft: np.ndarray
    raw_q: np.ndarray
    refined: bool
    code: np.ndarray
    status: np.ndarray
    hull_distance_ft: np.ndarray

    @property
    def ok(self) -> np.ndarray:
        """`(...)` bool: in the workspace, legal and within the tolerance."""
        return np.asarray(self.code == R_OK)

    @property
    def reason(self) -> np.ndarray:
        """`(...)` str: "" when ok, else one of `REASONS`."""
        return np.asarray(_REASON_ARRAY[self.code])

    @property
    def partial(self) -> np.ndarray:
        """`(...)` bool: the answer interpolates only some of its cell's corners: a cell
        with unreached corners (its reached part) or a seam cell (one branch's corners)."""
        return np.asarray((self.status == STATUS_PARTIAL) | (self.status == STATUS_SEAM))

    @property
    def seam(self) -> np.ndarray:
        """`(...)` bool: the target lies in a seam cell, where the table's answer switches
        between branches of solutions (a path crossing it jumps)."""
        return np.asarray(self.status == STATUS_SEAM)

    @property
    def extrapolated(self) -> np.ndarray:
        """`(...)` bool: the target lies beyond the reached cells (`hull_distance_ft` from
        them) and was answered exactly, by continuation from the nearest point of their
        hull (or, where that does not reach, by the nearest-point search: deterministic,
        but not continuous with its neighbours); `ok` where legal."""
        return np.asarray(self.status == STATUS_EXTRAPOLATED)

    @property
    def cell_note(self) -> np.ndarray:
        """`(...)` str: "" (a full cell of one branch), "partial cell", "seam cell: one
        branch", "out of workspace" or "extrapolated"; says why `partial` is set even
        where `ok` is."""
        return np.asarray(_CELL_NOTE_ARRAY[self.status])


_FIRST_JOINT = np.array(FIRST_JOINT_OF_INDEPENDENT, dtype=np.int64)
_LEGAL_REASON = np.isin(np.arange(len(REASONS)), [R_OK, R_PARTIAL, R_TOLERANCE, R_SEAM])
"""Per reason code: whether an answer of that reason has a legal configuration (exact or
not)."""
_REASON_ARRAY = np.array(REASONS)
_CELL_NOTE_ARRAY = np.array(CELL_NOTES)
_NO_MAST = np.empty(0)
_NO_OFFSET = np.empty((0, N_POSITIONING))


class _Raw(NamedTuple):
    """What the solve kernel (or its numpy version) writes for a flat batch of N targets."""

    q: np.ndarray  # (N, 20) rad
    raw: np.ndarray  # (N, 20) rad
    tcp: np.ndarray  # (N, 3) ft, of q
    error: np.ndarray  # (N,) ft, of q to the target
    status: np.ndarray  # (N,) STATUS_*
    reason: np.ndarray  # (N,) R_*

    @classmethod
    def allocate(cls, n: int, refine: bool) -> _Raw:
        """Outputs for n targets; without refinement q and raw are one array (equal)."""
        q = np.empty((n, N_JOINTS))
        raw = np.empty((n, N_JOINTS)) if refine else q
        int8 = np.int8
        return cls(q, raw, np.empty((n, 3)), np.empty(n), np.empty(n, int8), np.empty(n, int8))
