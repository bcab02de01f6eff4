"""Why the default table keeps a seam near the floor by the mast: evidence, as JSON.

    python bench/branches.py                 # x 16..24 ft, z 1..8 ft, 1 ft; ~2 min
    python bench/branches.py --starts 60     # a quicker, coarser look

Near the floor close to the mast two families of legal configurations reach the nodes: a
*hook* (stages 1-3 bent far out, stage 4 bent back inward: stage-4 pitch near -30 deg) and
a *curl* (stage 4 bent further outward: stage-4 pitch positive). For each node of the
region this samples the legal configurations reaching it with the stage-4 pitch held at
each value of a 2.5-deg grid over its range (`--starts` random starts per value, each
polished onto the node by damped least squares, then an ES pass and a second polish; a
start counts when it ends legal within 1 inch). The feasible stage-4 pitches of a node
then show its families and the gap between them.

A table that reaches two neighbouring nodes, one with a hook and the other with a curl,
has a joint step there of at least (the curl's lowest pitch) - (the hook's highest pitch);
with the sampling's resolution taken against it (2.5 deg at each end), the edge is over
10 deg for sure when that difference exceeds 15 deg. Nodes that only a hook reaches must
hold a hook, nodes that only a curl reaches a curl, so every path of neighbouring nodes
from the one kind to the other has such an edge somewhere: the minimum cut of the region's
grid (hook-only nodes on one side, curl-only on the other, those edges cost 1, all others
0) is a lower bound on the number of edges over 10 deg of *any* table that reaches these
nodes. It is evidence from sampling, not a proof: a family member that no start found
could narrow a gap.

The JSON also lists the edges over 10 deg of the committed table (`--table`) in the region.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import maximum_flow

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from emma import default_model, load_table
from emma.arm.spec import INDEPENDENT_JOINT_NAMES, N_POSITIONING
from emma.training.es import Batch, StrategyParameters, es_pass, polish
from emma.training.profiles import get_profile

STAGE4_PITCH = INDEPENDENT_JOINT_NAMES.index("stage4_pitch")
RESOLUTION_DEG = 2.5
SPLIT_DEG = -7.5  # hooks below, curls above (the gap lies across it where there is one)
BOUND_DEG = 10.0
TOLERANCE_FT = 1.0 / 12.0
SEED = 0


def feasible_pitches(
    targets: np.ndarray, pitches_rad: np.ndarray, starts: int, rng: np.random.Generator
) -> np.ndarray:
    """`(nodes, pitches)` bool: a legal configuration reaching the node was found with the
    stage-4 pitch held at that value."""
    model = default_model()
    free = np.arange(N_POSITIONING) > 0
    free[STAGE4_PITCH] = False
    n_nodes, n_pitch = len(targets), len(pitches_rad)
    count = n_nodes * n_pitch * starts
    q = np.zeros((count, N_POSITIONING))
    lower = model.independent_lower[:N_POSITIONING]
    upper = model.independent_upper[:N_POSITIONING]
    q[:, 1:] = rng.uniform(lower[1:], upper[1:], (count, N_POSITIONING - 1))
    q[:, STAGE4_PITCH] = np.tile(np.repeat(pitches_rad, starts), n_nodes)
    batch = Batch(
        model, get_profile("no-margin"), np.repeat(targets, n_pitch * starts, axis=0), free, q
    )
    everyone = np.arange(count)
    polish(batch, everyone, 40, 0.5)
    strategy = StrategyParameters(math.radians(10.0), 0.9, 5, 3, 6, 1e-4)
    es_pass(batch, np.ones(count, dtype=bool), strategy, rng)
    polish(batch, everyone, 40, 0.5)
    return np.asarray(batch.reached(TOLERANCE_FT).reshape(n_nodes, n_pitch, starts).any(axis=-1))


def intervals(values_deg: np.ndarray, feasible: np.ndarray) -> str:
    """The runs of feasible grid values, "first..last" (deg), comma-separated."""
    runs: list[list[float]] = []
    for value, ok in zip(values_deg.tolist(), feasible.tolist(), strict=True):
        if ok and runs and math.isclose(runs[-1][1] + RESOLUTION_DEG, value):
            runs[-1][1] = value
        elif ok:
            runs.append([value, value])
    return ", ".join(f"{a:g}..{b:g}" for a, b in runs)


def edge_name(a: tuple[float, float], b: tuple[float, float]) -> str:
    return f"({a[0]:g},{a[1]:g})-({b[0]:g},{b[1]:g})"


def minimum_cut(
    nodes: list[tuple[float, float]], hook_max: dict, curl_min: dict
) -> tuple[int, list[str]]:
    """Lower bound on the edges over the bound: (cut value, the cut's edges)."""
    index = {node: k for k, node in enumerate(nodes)}
    source, sink = len(nodes), len(nodes) + 1
    big = 10**6
    arcs: dict[tuple[int, int], int] = {}
    forced: dict[tuple[int, int], bool] = {}
    for node in nodes:
        if curl_min[node] is None:
            arcs[(source, index[node])] = big
        if hook_max[node] is None:
            arcs[(index[node], sink)] = big
    margin = 2.0 * RESOLUTION_DEG
    for x, z in nodes:
        for other in ((x + 1.0, z), (x, z + 1.0)):
            if other not in index:
                continue
            for a, b in (((x, z), other), (other, (x, z))):
                # a holds a hook, b a curl: the stage-4 pitch steps by at least this.
                if hook_max[a] is None or curl_min[b] is None:
                    continue
                if curl_min[b] - hook_max[a] - margin > BOUND_DEG:
                    arcs[(index[a], index[b])] = 1
                    forced[(index[a], index[b])] = True
    rows, cols = zip(*arcs, strict=True)
    graph = csr_matrix(
        (np.array(list(arcs.values()), dtype=np.int32), (rows, cols)),
        shape=(len(nodes) + 2, len(nodes) + 2),
    )
    flow = maximum_flow(graph, source, sink)
    # The source side of a minimum cut: what the residual graph still reaches.
    residual = (graph - flow.flow).toarray()
    side = np.zeros(len(nodes) + 2, dtype=bool)
    side[source] = True
    stack = [source]
    while stack:
        u = stack.pop()
        for v in np.flatnonzero(residual[u] > 0):
            if not side[v]:
                side[v] = True
                stack.append(int(v))
    cut = [
        edge_name(nodes[a], nodes[b])
        for (a, b) in forced
        if a < len(nodes) and b < len(nodes) and side[a] and not side[b]
    ]
    return int(flow.flow_value), sorted(cut)


def table_edges_over(path: str, nodes: set[tuple[float, float]]) -> dict[str, str]:
    """The committed table's edges over the bound with an end in the region."""
    table = load_table(path, default_model())
    grid = table.grid
    q10 = np.degrees(table.q10.reshape(-1, N_POSITIONING))
    flat = grid.nodes.reshape(-1, 3)
    reached = table.reached.reshape(-1)
    out = {}
    for a, b in grid.neighbour_pairs.tolist():
        if not (reached[a] and reached[b]):
            continue
        step = np.abs(q10[a, 1:] - q10[b, 1:])
        ends = [(float(flat[k, 0]), float(flat[k, 2])) for k in (a, b)]
        if step.max() > BOUND_DEG and any(end in nodes for end in ends):
            joint = INDEPENDENT_JOINT_NAMES[1 + int(step.argmax())]
            pitch = ", ".join(f"{q10[k, STAGE4_PITCH]:.1f}" for k in (a, b))
            out[edge_name(*ends)] = f"{step.max():.1f} deg in {joint}; stage-4 pitch {pitch} deg"
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--x-range", type=float, nargs=2, default=(16.0, 24.0))
    parser.add_argument("--z-range", type=float, nargs=2, default=(1.0, 8.0))
    parser.add_argument("--starts", type=int, default=120, help="random starts per pitch")
    parser.add_argument("--table", default="tables/default.npz")
    args = parser.parse_args()
    started = time.perf_counter()
    rng = np.random.default_rng(SEED)
    xs = np.arange(args.x_range[0], args.x_range[1] + 0.5)
    zs = np.arange(args.z_range[0], args.z_range[1] + 0.5)
    pitches_deg = np.arange(-30.0, 30.0 + 1e-9, RESOLUTION_DEG)
    region = [(float(x), float(z)) for x in xs for z in zs]
    targets = np.array([[x, 0.0, z] for x, z in region])
    feasible = np.concatenate(
        [
            feasible_pitches(targets[k : k + 12], np.radians(pitches_deg), args.starts, rng)
            for k in range(0, len(targets), 12)
        ]
    )
    per_node: dict[str, Any] = {}
    hook_max: dict[tuple[float, float], float | None] = {}
    curl_min: dict[tuple[float, float], float | None] = {}
    reached_nodes = []
    for node, row in zip(region, feasible, strict=True):
        hooks = pitches_deg[row & (pitches_deg < SPLIT_DEG)]
        curls = pitches_deg[row & (pitches_deg >= SPLIT_DEG)]
        if not row.any():
            continue
        reached_nodes.append(node)
        hook_max[node] = float(hooks.max()) if hooks.size else None
        curl_min[node] = float(curls.min()) if curls.size else None
        family = "both" if hooks.size and curls.size else ("hook" if hooks.size else "curl")
        per_node[f"({node[0]:g},{node[1]:g})"] = f"{family}: {intervals(pitches_deg, row)}"
    value, cut = minimum_cut(reached_nodes, hook_max, curl_min)
    table = table_edges_over(args.table, set(reached_nodes))
    print(
        json.dumps(
            {
                "benchmark": "branches",
                "region_ft": "x {:g}..{:g}, z {:g}..{:g}, 1 ft".format(
                    *args.x_range, *args.z_range
                ),
                "starts_per_pitch": args.starts,
                "pitch_resolution_deg": RESOLUTION_DEG,
                "stage4_pitch_feasible_deg": per_node,
                "edges_over_10_deg_lower_bound": value,
                "a_minimum_cut": cut,
                "table": args.table,
                "table_edges_over_10_deg_in_region": table,
                "wall_s": time.perf_counter() - started,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
