"""Fixtures of the station tests: a coarse table trained once, a station on a fake clock.

The table is trained by the real trainer on a coarse plane grid (3 ft spacing) and saved as
`default` in a temporary "committed tables" folder, so the tests do not depend on the
committed default table. The station's controller runs on a `FakeClock` and is stepped by
the tests (`station.controller.run_for(s)`), so nothing depends on the machine's speed.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from _station_helpers import signed_in_client
from fastapi.testclient import TestClient

from app.settings import Settings
from app.station import Station
from emma import default_model
from emma.control.clock import FakeClock
from emma.tables.grid import plane_grid
from emma.tables.table import save_table
from emma.training.trainer import TrainerSettings, train

COARSE_SPACING_FT = 3.0


@pytest.fixture(scope="session")
def committed_tables(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder standing for `tables/`: `default` (coarse, trained here) and `spare`."""
    folder = tmp_path_factory.mktemp("committed-tables")
    model = default_model()
    grid = plane_grid((15.0, 36.0), (1.0, 29.0), COARSE_SPACING_FT, model=model, name="coarse")
    table = train(model, grid, seed=0, settings=TrainerSettings(coevolution_passes=20))
    save_table(table, folder / "default.npz")
    shutil.copy(folder / "default.npz", folder / "spare.npz")
    return folder


@pytest.fixture
def make_settings(committed_tables: Path, tmp_path: Path) -> Callable[..., Settings]:
    def make(**overrides: Any) -> Settings:
        options: dict[str, Any] = {
            "data": tmp_path / "data",
            "tables_dir": committed_tables,
            "max_grid_nodes": 400,
            "cancel_grace_s": 5.0,
            "allowed_hosts": ("testserver",),  # TestClient's Host
            # Each lane's workers on its first call (a started station's four processes
            # and their warm-ups, where the test uses none of them).
            "eager_workers": False,
        }
        options.update(overrides)
        return Settings(**options)

    return make


@pytest.fixture
def clock() -> FakeClock:
    return FakeClock()


@pytest.fixture
def station(make_settings: Callable[..., Settings], clock: FakeClock) -> Iterator[Station]:
    """A station whose controller is stepped by the test (not started)."""
    with Station(make_settings(), clock=clock) as station:
        yield station


@pytest.fixture
def client(station: Station) -> Iterator[TestClient]:
    """A client signed in as an admin (a bearer token): the routes' own rules apply;
    tests/app/api/test_api_access.py checks the roles."""
    with signed_in_client(station) as client:
        yield client


@pytest.fixture(autouse=True)
def _no_station_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    """The developer's EMMA_* variables must not leak into the tests."""
    for name in list(os.environ):
        if name.startswith("EMMA_") and name != "EMMA_NUMBA":
            monkeypatch.delenv(name)


NEIGHBOUR = "while True:\n    sum(i * i for i in range(1000))\n"
"""A CPU-bound program (its own interpreter, at the normal priority)."""


@pytest.fixture
def neighbour() -> Iterator[None]:
    """Another program's CPU-bound process beside the station, for the test's length (the
    station shares its machine)."""
    process = subprocess.Popen([sys.executable, "-c", NEIGHBOUR])
    try:
        yield
    finally:
        process.kill()
        process.wait()
