"""bench/scale.py's cluster projection: the list scheduler and critical path it replays
the measured steps with."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))

import scale

from emma.training.tile import Step

A, B, C, D = (Step(1, n) for n in range(4))
GRAPH = {A: (), B: (A,), C: (A,), D: (B, C)}
COST = {A: 2.0, B: 3.0, C: 5.0, D: 1.0}


def test_one_worker_takes_the_sum_and_enough_workers_the_critical_path() -> None:
    assert scale._simulate(GRAPH, COST, 1) == 11.0
    assert scale._simulate(GRAPH, COST, 2) == 8.0  # A, then B and C together, then D
    assert scale._simulate(GRAPH, COST, 64) == 8.0
    assert scale._critical_path(GRAPH, COST) == 8.0


def test_a_step_waits_for_every_step_it_reads() -> None:
    # D reads B and C: with C slow it cannot start before 2 + 5.
    slow = {**COST, C: 50.0}
    assert scale._simulate(GRAPH, slow, 2) == 53.0
