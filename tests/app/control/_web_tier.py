"""A stand-in web tier for the process tests: starts a controller process, sets the arm
moving in teleop, says so on stdout, then lives until a test kills or freezes it.

    python _web_tier.py DATA TABLE.npz [LINK_TIMEOUT_S]
"""

from __future__ import annotations

import math
import sys
import threading
from pathlib import Path

from app.control.client import ProcessController
from app.tables import ActiveTable
from emma import default_model
from emma.control.controller import ControllerSettings
from emma.ik.table_ik import TableIK
from emma.tables.table import load_table


def main() -> None:
    data, table_path = Path(sys.argv[1]), Path(sys.argv[2])
    link_timeout_s = float(sys.argv[3]) if len(sys.argv) > 3 else 0.5
    model = default_model()
    table = load_table(table_path, model)
    active = ActiveTable("default", table_path, table, TableIK(model, table))
    controller = ProcessController(
        model,
        table=active,
        data=data,
        settings=ControllerSettings(link_timeout_s=link_timeout_s, operator_timeout_s=10.0),
    )
    controller.start()
    assert controller.wait_ready(300.0), controller.health()
    controller.set_mode("teleop")
    controller.set_joint_targets({"mast_roll": math.radians(90.0)})
    state = controller.wait_state(controller.state.tick + 5, timeout_s=10.0)
    print(f"MOVING {controller.health().pid} {state.tick}", flush=True)
    threading.Event().wait()


if __name__ == "__main__":
    main()
