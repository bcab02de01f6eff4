"""A second, independent method for the nodes the evolution strategy leaves unreached.

Each such node is first screened: damped least squares from many random starts at once,
clearances ignored — can the TCP get there at all within the joint limits? A node the
screen cannot reach (confirmed by least squares on the TCP error alone) is *out of
reach* if it is farther from the mast's end than the arm is long, else barred by the
*joint limits*. The others are tried by bounded nonlinear least squares
(`scipy.optimize.least_squares`, trust-region reflective, joint limits as bounds) from
the screen's solutions and from random starts, on residuals holding the TCP error and
the legality violations (tank clearance, self clearance, hard profile terms), so a zero
residual is a legal configuration at the node. When every start fails, the constraint
the best solution still breaks is the reason: *tank clearance*, *self clearance* or
*profile constraint*.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from emma.arm.clearance import is_legal
from emma.arm.kinematics import tcp_and_jacobian, wrap_angle
from emma.arm.model import Model
from emma.arm.spec import N_POSITIONING
from emma.tables.table import Reason
from emma.training.es import damped_step
from emma.training.evaluation import points_and_clearance
from emma.training.profiles import Profile, evaluate, expand10, profile_terms

VIOLATION_WEIGHT = 10.0
"""Residual per foot (or radian) of constraint violation, against 1 per foot of TCP error."""

FD_STEP_RAD = 1e-7
SCREEN_STARTS = 4
CONFIRM_EVALUATIONS = 15
"""Starts taken from the geometric screen for the full least-squares problem."""


class ReachabilityResult(NamedTuple):
    """Per node `(M,)`: q10 `(M, 10)` rad (best found), reached, distance_ft, reason
    (int8 `Reason` codes), and the FK evaluations spent (int)."""

    q10: np.ndarray
    reached: np.ndarray
    distance_ft: np.ndarray
    reason: np.ndarray
    fk_evaluations: int


class _Problem:
    """Residuals of one node for a chosen set of constraints, with a batched FD Jacobian."""

    def __init__(
        self,
        model: Model,
        profile: Profile,
        target: np.ndarray,
        base: np.ndarray,
        free: np.ndarray,
        *,
        tank: bool,
        self_clearance: bool,
        hard_profile: bool,
    ) -> None:
        self.model, self.profile, self.target = model, profile, target
        self.base, self.free = base, free
        self.tank, self.self_clearance, self.hard_profile = tank, self_clearance, hard_profile
        self.evaluations = 0

    def q10(self, x: np.ndarray) -> np.ndarray:
        q = np.broadcast_to(self.base, (*x.shape[:-1], N_POSITIONING)).copy()
        q[..., self.free] = x
        return q

    def residuals(self, xs: np.ndarray) -> np.ndarray:
        """Residual rows `(n, 6)` for free-joint vectors `xs` `(n, F)`."""
        q = self.q10(xs)
        self.evaluations += len(q)
        result = points_and_clearance(self.model, expand10(q))
        arm = self.model.arm
        out = np.zeros((len(q), 6))
        out[:, :3] = result.points[:, -1, :] - self.target
        if self.tank:
            out[:, 3] = VIOLATION_WEIGHT * np.maximum(arm.tank_clearance_ft - result.tank_ft, 0.0)
        if self.self_clearance:
            out[:, 4] = VIOLATION_WEIGHT * np.maximum(arm.self_clearance_ft - result.self_ft, 0.0)
        if self.hard_profile:
            hard = profile_terms(self.model, self.profile, q, result.points)[1]
            out[:, 5] = VIOLATION_WEIGHT * hard
        return out

    def accepts(self, q10: np.ndarray, tolerance_ft: float) -> bool:
        """True when `q10` `(10,)` puts the TCP within tolerance with no violation."""
        r = self.residuals(q10[self.free][None, :])[0]
        return bool(np.linalg.norm(r[:3]) <= tolerance_ft and not r[3:].any())

    def fun(self, x: np.ndarray) -> np.ndarray:
        return self.residuals(x[None, :])[0]

    def jac(self, x: np.ndarray) -> np.ndarray:
        # One batched evaluation of the forward differences instead of F + 1 scalar calls.
        xs = np.vstack([x, x + FD_STEP_RAD * np.eye(x.size)])
        r = self.residuals(xs)
        return ((r[1:] - r[0]) / FD_STEP_RAD).T


def _solve(
    problem: _Problem,
    starts: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    tolerance_ft: float,
    max_evaluations: int,
) -> tuple[np.ndarray, bool]:
    """Least squares from each start until one is accepted; the best q10 and success."""
    from scipy.optimize import least_squares  # here: scipy.optimize costs every process 0.2 s

    best_q, best_cost = problem.q10(starts[0]), np.inf
    for start in starts:
        solution = least_squares(
            problem.fun,
            np.clip(start, lower, upper),
            jac=problem.jac,
            bounds=(lower, upper),
            method="trf",
            max_nfev=max_evaluations,
            xtol=1e-10,
            ftol=1e-8,
            gtol=1e-10,
        )
        q = problem.q10(solution.x)
        if problem.accepts(q, tolerance_ft):
            return q, True
        if solution.cost < best_cost:
            best_q, best_cost = q, solution.cost
    return best_q, False


GEOMETRIC_STARTS = 24
GEOMETRIC_ITERATIONS = 40
STEP_SCALES = (1.0, 0.5, 0.25)


def geometric_screen(
    model: Model,
    targets: np.ndarray,
    base_q10: np.ndarray,
    free: np.ndarray,
    rng: np.random.Generator,
    *,
    starts: int = GEOMETRIC_STARTS,
    iterations: int = GEOMETRIC_ITERATIONS,
    damping: float = 0.5,
) -> tuple[np.ndarray, np.ndarray, int]:
    """How close the TCP can get to each target `(M, 3)` within the joint limits, the
    clearances ignored: damped least squares from `base_q10` `(M, 10)` and `starts - 1`
    random starts per target, all in one batch.

    Returns the configurations `(M, starts, 10)` (rad), their TCP distances `(M, starts)`
    (ft) and the FK evaluations spent. A target none of them gets near is out of the
    arm's reach or barred by its joint limits, whatever the clearances.
    """
    lower = model.independent_lower[:N_POSITIONING]
    upper = model.independent_upper[:N_POSITIONING]
    m = len(targets)
    q = np.repeat(np.asarray(base_q10, dtype=np.float64)[:, None, :], starts, axis=1)
    draw = rng.uniform(lower, upper, (m, starts - 1, N_POSITIONING))
    q[:, 1:, free] = draw[..., free]
    q = q.reshape(m * starts, N_POSITIONING)
    goal = np.repeat(targets, starts, axis=0)
    distance = np.linalg.norm(model.tcp(expand10(q)) - goal, axis=-1)
    evaluations = len(q)
    for _ in range(iterations):
        tcp, J = tcp_and_jacobian(model.arm, expand10(q))
        step = damped_step(J * free, goal - tcp, q, lower, upper, free, damping)
        trials = np.stack([np.clip(q + f * step, lower, upper) for f in STEP_SCALES], axis=1)
        reach = np.linalg.norm(model.tcp(expand10(trials)) - goal[:, None, :], axis=-1)
        evaluations += len(q) * (1 + len(STEP_SCALES))
        best = np.argmin(reach, axis=1)
        better = reach[np.arange(len(q)), best] < distance
        q[better] = trials[better, best[better]]
        distance[better] = reach[better, best[better]]
    return q.reshape(m, starts, N_POSITIONING), distance.reshape(m, starts), evaluations


def second_opinion(
    model: Model,
    profile: Profile,
    targets: np.ndarray,
    base_q10: np.ndarray,
    free: np.ndarray,
    *,
    tolerance_ft: float,
    restarts: int,
    seed: int,
    max_evaluations: int = 30,
) -> ReachabilityResult:
    """Try to reach each target `(M, 3)` (ft) by least squares with legality.

    base_q10: `(M, 10)` the configuration the trainer has for the node (its first start,
    and the value of the fixed joints, e.g. the mast of a plane table). free: `(10,)` bool.
    A batched geometric screen (`geometric_screen`) first finds, per target, starts that
    put the TCP on it; bounded least squares with the legality residuals then runs from
    those and from `restarts` random starts. A target the screen cannot reach is checked
    once more by least squares on the TCP error alone before it is called out of reach.
    """
    rng = np.random.default_rng(seed)
    lower = model.independent_lower[:N_POSITIONING][free]
    upper = model.independent_upper[:N_POSITIONING][free]
    arm = model.arm
    mast_end = np.array([0.0, 0.0, arm.z_top_ft - arm.mast_length_ft])
    arm_length = sum(arm.link_lengths_ft[1:])
    m = len(targets)
    q_out = np.array(base_q10, dtype=np.float64)
    reached = np.zeros(m, dtype=bool)
    reason = np.full(m, Reason.OUT_OF_REACH, dtype=np.int8)
    screened, screen_distance, evaluations = geometric_screen(model, targets, q_out, free, rng)
    distance = screen_distance.min(axis=1)

    for i in range(m):
        target, base = targets[i], q_out[i].copy()
        order = np.argsort(screen_distance[i], kind="stable")
        on_target = screened[i][order][screen_distance[i][order] <= tolerance_ft][:, free]

        def attempt(
            starts: np.ndarray,
            constraints: tuple[bool, bool, bool],
            budget: int,
            target: np.ndarray = target,
            base: np.ndarray = base,
        ) -> tuple[np.ndarray, bool]:
            nonlocal evaluations
            tank, self_clearance, hard_profile = constraints
            problem = _Problem(
                model,
                profile,
                target,
                base,
                free,
                tank=tank,
                self_clearance=self_clearance,
                hard_profile=hard_profile,
            )
            found = _solve(problem, starts, lower, upper, tolerance_ft, budget)
            evaluations += problem.evaluations
            return found

        if on_target.size == 0:
            # Confirm with least squares on the TCP error alone, from the screen's best.
            nearest = screened[i][order[0]][free][None, :]
            if not attempt(nearest, (False, False, False), CONFIRM_EVALUATIONS)[1]:
                far = np.linalg.norm(target - mast_end) > arm_length
                reason[i] = Reason.OUT_OF_REACH if far else Reason.JOINT_LIMITS
                continue
            on_target = nearest
        random_starts = rng.uniform(lower, upper, (restarts, lower.size))
        starts = np.vstack([base[free][None, :], on_target[:SCREEN_STARTS], random_starts])
        q, ok = attempt(starts, (True, True, True), max_evaluations)
        result = evaluate(model, profile, q[None, :], target[None, :])
        distance[i] = float(result.distance_ft[0])
        if ok:
            q_out[i], reached[i], reason[i] = q, True, Reason.REACHED
        elif result.tank_ft[0] < arm.tank_clearance_ft:
            reason[i] = Reason.TANK_CLEARANCE
        elif result.self_ft[0] < arm.self_clearance_ft:
            reason[i] = Reason.SELF_CLEARANCE
        elif not result.hard_ok[0]:
            reason[i] = Reason.PROFILE
        else:
            # Legal but not close enough: the clearances hold it off the target.
            reason[i] = Reason.TANK_CLEARANCE
    return ReachabilityResult(q_out, reached, distance, reason, evaluations)


EXACT_FT = 1e-4
"""A configuration whose TCP is this near its target (ft) answers it exactly."""
SLACK_FT = 1e-3
"""The nearest-point search aims at clearances this much above the legal ones (ft), so its
optimum, which leans on a constraint, stays legal."""
SEARCH_WEIGHT = 100.0
"""Residual per foot of clearance short of the aim, against 1 per foot of TCP error."""


class NearestLegal(NamedTuple):
    """Per target `(M,)`: the best legal configuration found, q10 `(M, 10)` rad (NaN when
    no start ended legal), its TCP `(M, 3)` ft, its distance_ft to the target (inf when
    none), exact (distance within `EXACT_FT`), and the FK evaluations spent (int)."""

    q10: np.ndarray
    tcp_ft: np.ndarray
    distance_ft: np.ndarray
    exact: np.ndarray
    fk_evaluations: int


def nearest_legal(
    model: Model,
    targets: np.ndarray,
    *,
    starts: int = 16,
    seed: int = 0,
    max_evaluations: int = 60,
    stop_when_exact: bool = True,
    extra_starts: np.ndarray | None = None,
) -> NearestLegal:
    """The legal configuration whose TCP comes nearest each target `(M, 3)` (ft): an
    exhaustive multi-start search, the reference for the table IK at its workspace edge.

    All 10 positioning joints are free (the mast too). Per target, the geometric screen's
    best `starts // 2` starts and `starts - starts // 2` random ones, each polished by
    bounded least squares (joint limits as bounds) on the TCP error and the clearances
    short of the legal ones plus `SLACK_FT`, weighted by `SEARCH_WEIGHT`; every result is
    judged by `emma.arm.clearance.is_legal` and the nearest legal one kept. stop_when_exact:
    stop at the first start that reaches the target exactly (for reachability; the nearest
    point of an unreachable target tries every start). extra_starts: `(M, K, 10)` rad more
    starts per target, tried first (a candidate answer: the search then finds it or
    better). Deterministic for a seed; slow
    (tenths of a second a target): for tests and benchmarks, not for the IK.
    """
    from scipy.optimize import least_squares

    rng = np.random.default_rng(seed)
    targets = np.asarray(targets, dtype=np.float64).reshape(-1, 3)
    m = len(targets)
    free = np.ones(N_POSITIONING, dtype=bool)
    lower = model.independent_lower[:N_POSITIONING]
    upper = model.independent_upper[:N_POSITIONING]
    middle = 0.5 * (lower + upper)
    screened, screen_distance, evaluations = geometric_screen(
        model, targets, np.broadcast_to(middle, (m, N_POSITIONING)), free, rng
    )
    arm = model.arm
    aim = np.array([arm.tank_clearance_ft, arm.self_clearance_ft]) + SLACK_FT
    q_out = np.full((m, N_POSITIONING), np.nan)
    tcp_out = np.full((m, 3), np.nan)
    distance = np.full(m, np.inf)
    for i in range(m):
        target = targets[i]
        count = 0

        def residuals(xs: np.ndarray, target: np.ndarray = target) -> np.ndarray:
            nonlocal count
            count += len(xs)
            result = points_and_clearance(model, expand10(xs))
            out = np.empty((len(xs), 5))
            out[:, :3] = result.points[:, -1, :] - target
            out[:, 3] = SEARCH_WEIGHT * np.maximum(aim[0] - result.tank_ft, 0.0)
            out[:, 4] = SEARCH_WEIGHT * np.maximum(aim[1] - result.self_ft, 0.0)
            return out

        def jacobian(x: np.ndarray) -> np.ndarray:
            xs = np.vstack([x, x + FD_STEP_RAD * np.eye(x.size)])
            r = residuals(xs)
            return ((r[1:] - r[0]) / FD_STEP_RAD).T

        order = np.argsort(screen_distance[i], kind="stable")[: starts // 2]
        tries = np.vstack(
            [
                np.empty((0, N_POSITIONING)) if extra_starts is None else extra_starts[i],
                screened[i][order],
                rng.uniform(lower, upper, (starts - len(order), N_POSITIONING)),
            ]
        )
        for start in tries:
            solution = least_squares(
                lambda x: residuals(x[None, :])[0],
                np.clip(start, lower, upper),
                jac=jacobian,
                bounds=(lower, upper),
                method="trf",
                max_nfev=max_evaluations,
                xtol=1e-12,
                ftol=1e-12,
                gtol=1e-12,
            )
            q = np.clip(solution.x, lower, upper)
            if not bool(is_legal(model, expand10(q))):
                continue
            tcp = model.tcp(expand10(q))
            d = float(np.linalg.norm(tcp - target))
            if d < distance[i]:
                q_out[i], tcp_out[i], distance[i] = q, tcp, d
            if stop_when_exact and d <= EXACT_FT:
                break
        evaluations += count
    return NearestLegal(q_out, tcp_out, distance, distance <= EXACT_FT, evaluations)


def least_joint_change(
    model: Model,
    q_from: np.ndarray,
    targets: np.ndarray,
    starts: np.ndarray,
    scale: np.ndarray | None = None,
) -> np.ndarray:
    """Per target `(M, 3)` (ft): the least largest joint change (rad, `(M,)`) from q_from
    `(M, 10)` to a configuration within the joint limits whose TCP is the target — the
    joint path's floor. Any joint path from q_from to an answer at the target has a step at
    least this divided by the number of steps, so a continuous IK that answers q_from
    somewhere cannot step less per TCP step on the way (an estimate: SLSQP on
    min t, |q - q_from| <= t, TCP(q) = target, from each of starts `(M, K, 10)` rad and
    q_from; the clearances are left out, which only lowers it). NaN where no start reaches
    the target within `EXACT_FT`. scale `(10,)`: each joint's change is measured divided by
    it (the velocity limits: the least time at them, s; default 1: rad). For benchmarks and
    tests: tens of ms a target.
    """
    from scipy.optimize import minimize

    q_from = np.asarray(q_from, dtype=np.float64).reshape(-1, N_POSITIONING)
    targets = np.asarray(targets, dtype=np.float64).reshape(-1, 3)
    starts = np.asarray(starts, dtype=np.float64).reshape(len(targets), -1, N_POSITIONING)
    lower = model.independent_lower[:N_POSITIONING]
    upper = model.independent_upper[:N_POSITIONING]
    bounds = [*zip(lower, upper, strict=True), (0.0, None)]
    per = np.ones(N_POSITIONING) if scale is None else np.asarray(scale, dtype=np.float64)
    # |q - q_from| <= t per as 20 linear inequalities  t per -/+ (q - q_from) >= 0
    eye, column = np.eye(N_POSITIONING), per.reshape(-1, 1)
    spread = np.vstack([np.hstack([-eye, column]), np.hstack([eye, column])])
    out = np.full(len(targets), np.nan)
    cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    def tcp_jacobian(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The TCP and its Jacobian at x (q and t): SLSQP asks for the constraint and its
        Jacobian at the same x one after the other, so the last one is kept."""
        key = x.tobytes()
        if key not in cache:
            cache.clear()
            tcp, jacobian = tcp_and_jacobian(model.arm, expand10(x[:-1]))
            cache[key] = tcp, np.hstack([jacobian, np.zeros((3, 1))])
        return cache[key]

    for i, (origin, target) in enumerate(zip(q_from, targets, strict=True)):
        shift = np.concatenate([-origin, origin])
        constraints = [
            {
                "type": "eq",
                "fun": lambda x, t=target: tcp_jacobian(x)[0] - t,
                "jac": lambda x: tcp_jacobian(x)[1],
            },
            {"type": "ineq", "fun": lambda x, s=shift: spread @ x - s, "jac": lambda x: spread},
        ]
        for start in np.vstack([starts[i], origin]):
            # The mast the short way round from q_from (its -180 and 180 deg are one pose).
            start = start.copy()
            start[0] = origin[0] + wrap_angle(start[0] - origin[0])
            start = np.clip(start, lower, upper)
            solution = minimize(
                lambda x: x[-1],
                np.append(start, (np.abs(start - origin) / per).max()),
                jac=lambda x: np.eye(N_POSITIONING + 1)[-1],
                method="SLSQP",
                bounds=bounds,
                constraints=constraints,
                options={"maxiter": 300, "ftol": 1e-12},
            )
            for q in (start, np.clip(solution.x[:-1], lower, upper)):  # the start may be best
                reached = np.linalg.norm(model.tcp(expand10(q)) - target) <= EXACT_FT
                change = float((np.abs(q - origin) / per).max())
                if reached and (np.isnan(out[i]) or change < out[i]):
                    out[i] = change
    return out
