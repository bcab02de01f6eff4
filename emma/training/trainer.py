"""Training IK tables: the paper's (1+1)-ES and co-evolution, then our improvements.

`train(model, grid, profile=..., settings=..., seed=...)` returns a `Table`. A run is:

1. seeding: ``walk`` (ours: solve one anchor near the middle of the grid from many random
   starts and grow its region through the grid by continuation, each node starting from a
   solved neighbour and polished onto its target without a posture pull, or carried there
   in short moves of the target, so that all it reaches lie on one branch of solutions;
   then anchors spread over the nodes still unreached), ``neighbour`` (the paper: random
   legal starts, and at every pass an unreached node may take a reached neighbour's
   solution) or ``random``;
2. solve passes of the (1+1)-ES (`emma.training.es`) on the nodes not yet converged, each followed
   by a damped-least-squares polish when ``polish`` is on (ours);
3. reachability (ours): nodes still unreached are tried by least squares from random
   starts (`emma.training.reachability`); only if that fails too are they marked unreachable;
4. co-evolution (`emma.training.coevolution`): ``alternating`` (the paper), ``penalty_strict``,
   ``penalty_relaxed``, ``both``, ``smooth`` (ours) or ``none``. ``smooth`` also offers
   every node its exact symmetric twins (`emma.arm.symmetry`), leaves uncoupled the seams
   between regions of different walks (another branch: pulling them together would bend
   both), moves nodes across a seam when that leaves fewer joint steps over 10 deg, and
   pulls the yaws and the wrist roll towards the plane;
5. a final polish of the TCP (ours) and the table, checked with the model's own FK and
   legality.

All nodes advance together in each numpy call; the mast stays 0 on plane tables. The same
model, grid, profile, settings and seed give the same arrays, bit for bit.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, replace
from datetime import UTC, datetime
from typing import Any

import numpy as np

from emma.arm.model import Model
from emma.arm.spec import N_POSITIONING
from emma.errors import ConfigurationError
from emma.tables.grid import Grid, inside_tank
from emma.tables.table import Reason, Table, model_meta, neighbour_penalty
from emma.training.es import es_pass, random_configurations
from emma.training.profiles import Profile, evaluate, expand10, get_profile
from emma.training.reachability import second_opinion
from emma.training.seeding import Seeder
from emma.training.settings import (
    COEVOLUTIONS,
    SCHEDULES,
    SEEDINGS,
    SETTING_RANGES,
    SETTING_UNITS,
    WHOLE_SETTINGS,
    CancelCallback,
    Coevolution,
    ProgressCallback,
    Seeding,
    TrainerSettings,
    TrainingProgress,
    WarmStart,
)
from emma.training.smoothing import Smoother
from emma.world.impact import table_impact


class _Run(Seeder, Smoother):
    """One training run: its state (`RunState`), seeding (`Seeder`), the solve passes, the
    second method on the nodes still unreached, co-evolution (`Smoother`) and the table."""

    def solve(self) -> None:
        """Distance passes of the (1+1)-ES until every node is reached or progress stalls."""
        s = self.settings
        if self.warm is not None:
            self.warm_start()
            if self.warm.grow:
                self.walk(from_given=True)
        elif s.seeding == "walk":
            self.walk()
        else:
            random_configurations(
                self.batch, np.arange(self.batch.size), self.rng, s.random_tries, self.mast
            )
            self.report("seed")
        best_reached, stalled = int(self.reached().sum()), 0
        for _ in range(s.solve_passes):
            converged = self.batch.hard_ok & (self.batch.distance_ft <= s.converged_ft)
            converged |= self.fixed
            if converged.all():
                break
            if s.seeding != "random":
                taken = self.seed_from_neighbours(np.flatnonzero(~self.reached()))
                self.polish(taken)
            es_pass(self.batch, ~converged, s.strategy, self.rng)
            self.polish(np.flatnonzero(~converged))
            self.report("solve")
            reached = int(self.reached().sum())
            stalled = 0 if reached > best_reached else stalled + 1
            best_reached = max(best_reached, reached)
            if stalled >= s.stall_passes:
                break

    def prove(self) -> None:
        """The second method on the nodes still unreached; set their reasons."""
        pending = np.flatnonzero(~self.reached())
        self._classify(pending)
        if not self.settings.reachability or pending.size == 0:
            return
        result = second_opinion(
            self.model,
            self.profile,
            self.batch.targets[pending],
            self.batch.q[pending],
            self.free,
            tolerance_ft=self.tolerance,
            restarts=self.settings.reachability_restarts,
            seed=int(self.rng.integers(2**31)),
        )
        self.extra_evaluations += result.fk_evaluations
        found = result.reached
        if found.any():
            index = pending[found]
            evaluation = self.batch.evaluate(result.q10[found], index)
            self.batch.commit(index, result.q10[found], evaluation, np.ones(index.size, bool))
            self.batch.kept[index] = 0
            self.polish(index)
        self.reason[pending[~found]] = result.reason[~found]
        self.proven[pending[~found]] = True
        self.report("reachability")

    def _classify(self, index: np.ndarray) -> None:
        """Reasons from the best configuration found (used without the second method)."""
        arm = self.model.arm
        result = evaluate(self.model, self.profile, self.batch.q[index], self.batch.targets[index])
        reason = np.full(index.size, Reason.OUT_OF_REACH, dtype=np.int8)
        reason[~result.hard_ok] = Reason.PROFILE
        reason[result.self_ft < arm.self_clearance_ft] = Reason.SELF_CLEARANCE
        reason[result.tank_ft < arm.tank_clearance_ft] = Reason.TANK_CLEARANCE
        self.reason[index] = reason

    def finish(self) -> Table:
        """The last polish and the table, checked with the model's own FK and legality."""
        if self.settings.polish:
            self.polish(
                np.flatnonzero(self.reached() & ~self.fixed), posture=False, off_stops=False
            )
            self.report("polish")
        grid, model = self.grid, self.model
        q10 = np.zeros((grid.size, N_POSITIONING))
        q10[self.nodes] = self.batch.q
        q20 = expand10(self.batch.q)
        error = np.linalg.norm(model.tcp(q20) - self.batch.targets, axis=-1)
        final = evaluate(model, self.profile, self.batch.q, self.batch.targets)
        ok = final.hard_ok & model.is_legal(q20) & (error <= self.tolerance)
        still = np.flatnonzero(~ok)
        self._classify(still[~self.proven[still]])
        reason = np.full(grid.size, Reason.OUTSIDE_TANK, dtype=np.int8)
        reason[self.nodes] = np.where(ok, Reason.REACHED, self.reason)
        error_ft = np.full(grid.size, np.nan)
        error_ft[self.nodes] = error
        reached = (reason == Reason.REACHED).reshape(grid.shape)
        q10 = q10.reshape(*grid.shape, N_POSITIONING)
        meta = {
            **model_meta(model),
            "profile": self.profile.to_dict(),
            "settings": self.settings.to_dict(),
            "seed": self.seed,
            "tolerance_ft": self.tolerance,
            "duration_s": time.perf_counter() - self.started,
            "fk_evaluations": self.fk_evaluations(),
            "counters": {
                **self.batch.counters.to_dict(),
                "reachability_evaluations": self.extra_evaluations,
                "passes": self.pass_number,
                "coevolution_reverted": self.reverted,
                "seam_edges": self.seams,
                "branch_moves": self.branch_moves,
            },
            "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        }
        table = Table(
            grid=grid,
            q10=q10,
            reached=reached,
            error_ft=error_ft.reshape(grid.shape),
            penalty=neighbour_penalty(grid, q10, reached),
            reason=reason.reshape(grid.shape),
            meta=meta,
        )
        self.report("done")
        return replace(table, meta={**meta, "stats": table.stats()})


def checked_inputs(
    grid: Grid, profile: str | Profile, settings: TrainerSettings | None, seed: int
) -> tuple[Profile, TrainerSettings]:
    """The profile and settings of a training run; raises `ConfigurationError` for a bad
    seed or a grid with no node inside the tank (shared by `train` and tiled training)."""
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise ConfigurationError(f"seed must be a whole number >= 0; got {seed!r}")
    if grid.n_inside == 0:
        raise ConfigurationError("the grid has no node inside the tank; nothing to train")
    return get_profile(profile), settings or TrainerSettings()


def train(
    model: Model,
    grid: Grid,
    *,
    profile: str | Profile = "default",
    settings: TrainerSettings | None = None,
    seed: int = 0,
    progress: ProgressCallback | None = None,
    cancel: CancelCallback | None = None,
    warm_start: WarmStart | None = None,
) -> Table:
    """Train an IK table for `grid` (see the module's docstring for the phases).

    warm_start: start from given configurations instead of seeding, and keep the fixed
    ones (incremental retraining: `retrain_for_world`).

    progress: called with a `TrainingProgress` at least once per pass. cancel: polled
    between passes; when it returns True, `CancelledError` is raised and nothing is kept.
    """
    chosen, chosen_settings = checked_inputs(grid, profile, settings, seed)
    run = _Run(model, grid, chosen, chosen_settings, seed, progress, cancel, warm_start)
    run.solve()
    run.prove()
    run.coevolve()
    return run.finish()


# ------------------------------------------------------------------ incremental retraining


@dataclass(frozen=True)
class RetrainReport:
    """What `retrain_for_world` did: nodes invalidated by the change, newly free, newly
    blocked, retrained, held fixed as their boundary, and kept from the old table."""

    invalidated: int
    freed: int
    blocked: int
    retrained: int
    fixed: int
    kept: int
    seconds: float

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _dilate(neighbours: np.ndarray, mask: np.ndarray, rings: int) -> np.ndarray:
    out = mask.copy()
    for _ in range(rings):
        grown = out.copy()
        valid = neighbours >= 0
        grown |= (out[np.maximum(neighbours, 0)] & valid).any(axis=1)
        out = grown
    return out


def retrain_for_world(
    old_model: Model,
    model: Model,
    old: Table,
    *,
    profile: str | Profile = "default",
    settings: TrainerSettings | None = None,
    seed: int = 0,
    halo: int = 1,
    progress: ProgressCallback | None = None,
    cancel: CancelCallback | None = None,
) -> tuple[Table, RetrainReport]:
    """The table `old` (trained for `old_model`) retrained for `model`, another world of
    the same arm and tank: only the nodes whose legality or neighbourhood changed.

    Changed: the reached nodes the new contents invalidate (`emma.world.impact.table_impact`),
    the nodes the old contents blocked and the new ones free, the nodes the new ones block.
    Retrained: those and `halo` rings of neighbours round them (and old unreached nodes
    there), started from the old configurations where those are still legal, trained
    against one more ring of old nodes held fixed; every other node keeps its old answer,
    which stays legal. Returns the table and a report.
    """
    started = time.perf_counter()
    grid = old.grid
    nodes = grid.nodes.reshape(-1, 3)
    if grid.kind == "plane":
        raise ConfigurationError("incremental retraining is for 3-D (volume) tables")
    base = old.grid.inside.reshape(-1) | ~inside_tank(old_model, nodes)
    inside = base & inside_tank(model, nodes)
    every = grid.with_inside(np.ones(grid.shape, dtype=bool)).neighbour_table
    reached_old = old.reached.reshape(-1)
    invalid = np.zeros(grid.size, dtype=bool)
    invalid[table_impact(old, model).nodes] = True
    freed = inside & ~old.grid.inside.reshape(-1)
    blocked = old.grid.inside.reshape(-1) & ~inside
    changed = invalid | freed | blocked
    retrain = _dilate(every, changed, halo) & inside
    retrain |= _dilate(every, changed, halo + 1) & inside & ~reached_old
    usable = reached_old & ~invalid & inside
    fixed = _dilate(every, retrain, 1) & ~retrain & usable
    warm = WarmStart(
        q10=old.q10,
        given=(usable & (retrain | fixed)).reshape(grid.shape),
        fixed=fixed.reshape(grid.shape),
    )
    part = train(
        model,
        grid.with_inside((retrain | fixed).reshape(grid.shape)),
        profile=profile,
        settings=settings,
        seed=seed,
        progress=progress,
        cancel=cancel,
        warm_start=warm,
    )
    q10 = old.q10.reshape(-1, N_POSITIONING).copy()
    reached = usable.copy()
    error = old.error_ft.reshape(-1).copy()
    reason = old.reason.reshape(-1).copy()
    reason[~inside] = Reason.OUTSIDE_TANK
    error[~inside] = np.nan
    reason[invalid] = Reason.TANK_CLEARANCE
    take = np.flatnonzero(retrain)
    q10[take] = part.q10.reshape(-1, N_POSITIONING)[take]
    reached[take] = part.reached.reshape(-1)[take]
    error[take] = part.error_ft.reshape(-1)[take]
    reason[take] = part.reason.reshape(-1)[take]
    new_grid = grid.with_inside(inside.reshape(grid.shape))
    reached_grid = reached.reshape(grid.shape)
    q10_grid = q10.reshape(*grid.shape, N_POSITIONING)
    seconds = time.perf_counter() - started
    report = RetrainReport(
        invalidated=int(invalid.sum()),
        freed=int(freed.sum()),
        blocked=int(blocked.sum()),
        retrained=int(retrain.sum()),
        fixed=int(fixed.sum()),
        kept=int((usable & ~retrain).sum()),
        seconds=seconds,
    )
    meta = {
        **old.meta,
        **model_meta(model),
        "duration_s": seconds,
        "incremental": {**report.to_dict(), "from_checksum": old.meta.get("checksum_sha256")},
    }
    table = Table(
        grid=new_grid,
        q10=q10_grid,
        reached=reached_grid,
        error_ft=error.reshape(grid.shape),
        penalty=neighbour_penalty(new_grid, q10_grid, reached_grid),
        reason=reason.reshape(grid.shape).astype(np.int8),
        meta=meta,
    )
    return table, report


__all__ = [  # the run's settings and callbacks live in emma.training.settings
    "COEVOLUTIONS",
    "SCHEDULES",
    "SEEDINGS",
    "SETTING_RANGES",
    "SETTING_UNITS",
    "WHOLE_SETTINGS",
    "CancelCallback",
    "Coevolution",
    "ProgressCallback",
    "RetrainReport",
    "Seeding",
    "TrainerSettings",
    "TrainingProgress",
    "WarmStart",
    "checked_inputs",
    "retrain_for_world",
    "train",
]
