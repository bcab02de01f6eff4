"""Answers beyond a table's reached cells: the edge layer and the continuation (see
`emma.ik.table_ik`'s docstring: "The edge layer" and what follows it).
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

from emma.arm import _kernels
from emma.arm.clearance import tank_clearances
from emma.arm.kinematics import wrap_angle
from emma.arm.spec import N_POSITIONING
from emma.ik import _ik_kernels
from emma.ik._ik_kernels import R_OK, R_OUT, STATUS_EXTRAPOLATED, STATUS_OUTSIDE
from emma.ik.answers import _FIRST_JOINT, _LEGAL_REASON, _NO_MAST, _NO_OFFSET, EDGE_LAYERS, _Raw
from emma.ik.cells import _one_side, expand_q10
from emma.ik.nearest import _kernel_input, _nearest_in_grid
from emma.ik.region import Region


class Beyond(Region):
    """Answers beyond the table's reached cells (a part of `TableIK`): the edge layer of
    configurations for the unreached nodes round the reached ones, and the continuation
    that carries a legal answer out to a target or to the nearest point a legal arm reaches."""

    # What TableIK gives this part, beyond what it gives `Region` (set in its __init__).
    _extrapolate: bool
    _contents: bool
    _refine_args: tuple[Any, ...]
    _edge_refine_args: tuple[Any, ...]
    _slide_refine_args: tuple[tuple[Any, ...], ...]
    _check_args: tuple[Any, ...]

    def _run(
        self, p: np.ndarray, mast: np.ndarray, offset: np.ndarray, refine: bool
    ) -> tuple[_Raw, int]:
        raise NotImplementedError

    def _answer_outside(
        self, flat: np.ndarray, raw: _Raw, mast: np.ndarray, offset: np.ndarray, refine: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        """Answer the targets of flat `(N, 3)` that `raw` (the batch's answers, updated in
        place) has outside the cells: for the nearest point of the reached cells' hull,
        then (refined, `extrapolate`) by continuation, from the edge layer's legal answer
        where it gave one that is not exact (`_settle_beyond`), else from the hull's
        answer. Returns nearest_ft `(N, 3)` and hull_distance_ft `(N,)` (also of the edge
        layer's answers)."""
        hull_distance = np.zeros(len(flat))
        nearest = flat.copy()
        beyond = raw.status == STATUS_EXTRAPOLATED
        if beyond.any():
            near = _nearest_in_grid(self._hull_cells, self._coords(flat[beyond]))
            hull_distance[beyond] = np.linalg.norm(
                self._world(flat[beyond], near) - flat[beyond], axis=-1
            )
        outside = raw.status == STATUS_OUTSIDE
        if not outside.any():
            return nearest, hull_distance
        near = self._world(
            flat[outside], _nearest_in_grid(self._hull_cells, self._coords(flat[outside]))
        )
        index = np.flatnonzero(outside)
        hull_distance[index] = np.linalg.norm(near - flat[index], axis=-1)
        nearest[index] = near
        # The edge layer's legal answers that are not exact keep their configuration: the
        # continuation starts there. The others take the hull point's answer.
        own = _LEGAL_REASON[raw.reason[index]]
        nearest[index[own]] = raw.tcp[index[own]]
        other = ~own
        inner_ok = np.zeros(len(index), dtype=bool)

        def at_hull(chosen: np.ndarray) -> _Raw:
            """The answers at the hull points of the outside targets `chosen` (mask)."""
            part = index[chosen]
            return self._run(
                near[chosen],
                mast[part] if len(mast) else _NO_MAST,
                offset[part] if len(offset) else _NO_OFFSET,
                refine,
            )[0]

        if other.any():
            inner = at_hull(other)
            for name, values in zip(_Raw._fields, inner, strict=True):
                getattr(raw, name)[index[other]] = values
            inner_ok[other] = inner.reason == R_OK
        raw.status[index] = STATUS_OUTSIDE
        raw.reason[index] = R_OUT
        if refine and self._extrapolate:
            start = index[own | inner_ok]
            self._extend(
                flat,
                start,
                raw.q[start][:, _FIRST_JOINT[:N_POSITIONING]],
                raw.tcp[start],
                raw,
                nearest,
            )
            # Where the layer's answer led to no exact one, once more from the hull's: the
            # nearer legal answer stands (two tries at an unreachable target's nearest point).
            again = own & (raw.status[index] != STATUS_EXTRAPOLATED)
            if again.any():
                inner = at_hull(again)
                ok = inner.reason == R_OK
                self._extend(
                    flat,
                    index[again][ok],
                    inner.q[ok][:, _FIRST_JOINT[:N_POSITIONING]],
                    inner.tcp[ok],
                    raw,
                    nearest,
                    only_nearer=True,
                )
        raw.error[outside] = np.linalg.norm(raw.tcp[outside] - flat[outside], axis=-1)
        return nearest, hull_distance

    def _extend(
        self,
        flat: np.ndarray,
        index: np.ndarray,
        start_q10: np.ndarray,
        start_tcp: np.ndarray,
        raw: _Raw,
        nearest: np.ndarray,
        only_nearer: bool = False,
    ) -> None:
        """Answer targets beyond the cells by continuation (in place).

        flat `(N, 3)` the targets; index `(M,)` those to answer, from the legal
        configurations start_q10 `(M, 10)` whose TCPs are start_tcp `(M, 3)`; raw (the
        whole batch) and nearest `(N, 3)` are updated. The continuation (`_continue`)
        reaches the target exactly (ok, `STATUS_EXTRAPOLATED`) or stops at the nearest point
        it can reach legally, which becomes `nearest_ft` (still out of workspace);
        only_nearer: only where that is exact or nearer than `nearest` already is.
        """
        if not len(index):
            return
        q10, tcp, exact, legal = self._continue(flat[index], start_tcp, start_q10)
        if only_nearer:
            gap = np.linalg.norm(tcp - flat[index], axis=-1)
            legal &= exact | (gap < np.linalg.norm(nearest[index] - flat[index], axis=-1))
        # An answer too near the tank's contents falls back to the hull's.
        index, q, tcp, exact = index[legal], expand_q10(q10[legal]), tcp[legal], exact[legal]
        raw.q[index] = q
        raw.tcp[index] = tcp
        nearest[index] = np.where(exact[:, None], flat[index], tcp)
        done = index[exact]
        raw.status[done] = STATUS_EXTRAPOLATED
        raw.reason[done] = R_OK

    def _continue(
        self,
        targets: np.ndarray,
        starts: np.ndarray,
        start_q10: np.ndarray,
        bounds: tuple[np.ndarray, np.ndarray] | None = None,
        compiled: bool | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """From legal configurations start_q10 `(M, 10)` whose TCPs are starts `(M, 3)`,
        the continuation towards targets `(M, 3)` (`_ik_kernels.extend_kernel`, reference:
        the start): the configurations `(M, 10)`, their TCPs `(M, 3)`, whether they reach
        the target `(M,)` and whether they are legal `(M,)` (the compiled check knows the
        tank, not its contents: those are checked here). bounds: per target, lower and
        upper `(M, 10)` rad that the refinement holds the joints within (inside the limits;
        default: the limits). compiled: run the compiled kernel (default: when the IK uses
        the kernels)."""
        kernel = _ik_kernels.extend_kernel
        if not (self._kernels if compiled is None else compiled):
            kernel = getattr(kernel, "py_func", kernel)  # the same loop, uncompiled
        m = len(targets)
        q10, tcp, how = np.empty((m, N_POSITIONING)), np.empty((m, 3)), np.empty(m, np.int8)
        bundles = (self._edge_refine_args, *self._slide_refine_args)
        targets, starts = _kernel_input(targets), _kernel_input(starts)
        start_q10 = np.array(start_q10, dtype=np.float64, order="C")
        exact_ft = float(self._refine_args[10])
        if bounds is None:
            kernel(targets, starts, start_q10, exact_ft, *bundles, self._check_args, q10, tcp, how)
            bounds_of: list[tuple[np.ndarray, np.ndarray]] = []
        else:
            bounds_of = list(zip(*bounds, strict=True))
        for k, (low, high) in enumerate(bounds_of):
            lower, upper = np.array(low, dtype=np.float64), np.array(high, dtype=np.float64)
            # Read-only like the bundles' own limits: one compiled signature of the kernel.
            lower.flags.writeable = upper.flags.writeable = False
            kernel(
                targets[k : k + 1],
                starts[k : k + 1],
                start_q10[k : k + 1],
                exact_ft,
                *((*b[:2], lower, upper, *b[4:]) for b in bundles),
                self._check_args,
                q10[k : k + 1],
                tcp[k : k + 1],
                how[k : k + 1],
            )
        legal = np.ones(m, dtype=bool)
        if self._contents and m:
            model = self._model
            legal_ft = model.arm.tank_clearance_ft
            points = model.chain_points(expand_q10(q10))
            legal = tank_clearances(model, points, cap_ft=legal_ft + 0.5) >= legal_ft
        return q10, tcp, how != _ik_kernels.NOT_REACHED, legal

    def _edge_layer(self) -> tuple[np.ndarray, np.ndarray]:
        """The edge layer of the table: configurations for the unreached nodes round the
        reached ones (see the module docstring).

        In up to `EDGE_LAYERS` rounds, every node not yet filled that has a filled face
        neighbour (reached, or filled in an earlier round) gets the continuation
        (`_continue`) from each such neighbour's configuration towards it. Of those that are
        legal and keep within `seam_deg` in every joint of the filled nodes round it (no new
        seam cell), the node takes the one that comes nearest it (the first of equals,
        neighbours in index order); with none, it stays unfilled. Returns q10 `(nodes, 10)`
        rad (a plane table's mast turned from the plane) and filled `(nodes,)` bool, the
        layer's nodes only.
        """
        table = self._table
        grid = table.grid
        shape, size, d = grid.shape, grid.size, grid.ndim
        q10 = table.q10.reshape(-1, N_POSITIONING).copy()
        if self._plane:
            q10[:, 0] = 0.0  # the plane of mast angle 0, where the nodes lie
        filled = table.reached.reshape(-1).copy()
        layer = np.zeros(size, dtype=bool)
        nodes = grid.nodes.reshape(-1, 3)
        # Per node, the index of each node round it (offsets in {-1, 0, 1}^d), -1 where none.
        position = np.indices(shape).reshape(d, -1).T
        offsets = [o for o in itertools.product((-1, 0, 1), repeat=d) if any(o)]
        around = np.full((size, len(offsets)), -1, dtype=np.int64)
        for k, offset in enumerate(offsets):
            moved = position + np.array(offset)
            inside = np.all((moved >= 0) & (moved < np.array(shape)), axis=1)
            around[inside, k] = np.ravel_multi_index(tuple(moved[inside].T), shape)
        faces = around[:, [k for k, o in enumerate(offsets) if sum(map(abs, o)) == 1]]
        seam_rad = math.radians(self._seam_deg)
        fast = _kernels.AVAILABLE  # compiled whenever numba runs: one layer per table
        for _ in range(EDGE_LAYERS):
            node, side = np.nonzero((faces >= 0) & ~filled[:, None] & filled[faces])
            if not len(node):
                break
            source = faces[node, side]
            order = np.lexsort((source, node))
            node, source = node[order], source[order]
            start_q10 = q10[source]
            starts = self._model.chain_points(expand_q10(start_q10))[:, -1]
            found, tcp, _, legal = self._continue(nodes[node], starts, start_q10, compiled=fast)
            near = around[node]
            known = (near >= 0) & filled[near]
            difference = found[:, None, :] - q10[near]
            if not self._plane:
                difference[..., 0] = wrap_angle(difference[..., 0])
            apart = np.where(known, np.abs(difference).max(axis=-1), 0.0).max(axis=1)
            usable = legal & (apart <= seam_rad)
            # Where no continuation keeps within the seam bound of the nodes round it, once
            # more with every joint held within that bound of them (if the start is). Where
            # those nodes lie on different branches already (more than twice the bound
            # apart), no configuration can: the nearest legal one is taken, a seam cell.
            again = np.flatnonzero(~np.isin(node, node[usable]))
            if len(again):
                limits = self._edge_refine_args[2:4]
                values = np.where(known[again, :, None], q10[near[again]], np.nan)
                lower = np.maximum(limits[0], np.nanmax(values, axis=1) - seam_rad)
                upper = np.minimum(limits[1], np.nanmin(values, axis=1) + seam_rad)
                between = np.any(lower > upper, axis=1)
                usable[again[between]] = legal[again[between]]
                fits = np.all((lower <= start_q10[again]) & (start_q10[again] <= upper), axis=1)
                fits &= ~between
                again = again[fits]
                more = self._continue(
                    nodes[node[again]],
                    starts[again],
                    start_q10[again],
                    (lower[fits], upper[fits]),
                    compiled=fast,
                )
                found[again], tcp[again] = more[0], more[1]
                usable[again] = more[3]
            distance = np.where(usable, np.linalg.norm(tcp - nodes[node], axis=-1), np.inf)
            best = np.lexsort((distance, node))
            first = best[np.r_[True, node[best][1:] != node[best][:-1]]]
            first = first[np.isfinite(distance[first])]
            if not len(first):
                break
            q10[node[first]] = found[first]
            filled[node[first]] = True
            layer[node[first]] = True
        if self._plane:
            _one_side(self._model, q10, layer, filled, faces, shape)
        q10.flags.writeable = layer.flags.writeable = False  # shared (`_EDGE_LAYERS`)
        return q10, layer
