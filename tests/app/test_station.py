"""The station with its controller process on the real clock: commands' answers, the stop
at close, table activation and its listeners."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from app.errors import NotStoppedError
from app.settings import Settings
from app.station import ActiveTable, Station


def test_close_brings_the_moving_arm_to_rest(make_settings: Callable[..., Settings]) -> None:
    station = Station(make_settings())
    station.start()
    assert station.wait_ready(300.0)
    assert station.controller_running and station.status == "ready"
    station.set_mode("teleop")
    tick = station.set_joint_targets_deg({"mast_roll": 20.0})
    state = station.state_after(tick)
    assert state.tick > tick and state.mode == "teleop"
    station.state_after(state.tick + 10, timeout_s=10.0)
    assert not station.controller.state.at_rest
    station.close()
    assert station.controller.state.at_rest
    assert station.controller.state.mode == "stopped"
    assert not station.controller.running
    station.close()  # idempotent


def test_activation_notifies_listeners(station: Station) -> None:
    seen: list[ActiveTable] = []
    unsubscribe = station.subscribe_table(seen.append)
    active = station.activate_table("spare")
    assert seen == [active] and active.name == "spare"
    unsubscribe()
    station.activate_table("default")
    assert len(seen) == 1


def test_activation_needs_the_stopped_mode(station: Station) -> None:
    station.set_mode("teleop")
    station.controller.run_ticks(1)
    with pytest.raises(NotStoppedError, match="mode is 'teleop'"):
        station.activate_table("spare")
    assert station.active_table.name == "default"


def test_close_stops_the_arm_even_while_a_browser_holds_control(
    make_settings: Callable[..., Settings],
) -> None:
    station = Station(make_settings())
    station.start()
    assert station.wait_ready(300.0)
    station.set_mode("teleop")
    station.set_joint_targets_deg({"mast_roll": 20.0})
    assert station.controller.claim_operator("browser-7")
    station.close()
    assert station.controller.state.at_rest
    assert station.controller.state.mode == "stopped"


def test_the_operator_timeout_setting_reaches_the_controllers_watchdog(
    make_settings: Callable[..., Settings],
) -> None:
    from app.station import OPERATOR_BACKSTOP

    station = Station(make_settings(operator_timeout_s=3.5))
    try:
        # The UI judges the page at the setting (its own silence); the controller's own
        # watchdog is the backstop behind it.
        assert station.settings.operator_timeout_s == 3.5
        assert station.controller.settings.operator_timeout_s == OPERATOR_BACKSTOP * 3.5
    finally:
        station.close()
    assert Settings().operator_timeout_s == 1.0  # SPEC: the operator's 1 s watchdog
