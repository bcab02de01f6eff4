"""The robot model: joints, limits, links and the tank (feet, degrees)."""

from __future__ import annotations

from dataclasses import asdict

from fastapi import APIRouter

from app.api.convert import joints_out
from app.api.deps import StationDep, Watch
from app.api.problems import problem_responses
from app.api.schemas.responses import RobotOut, TankOut
from emma.arm.spec import INDEPENDENT_JOINT_NAMES, JOINT_NAMES, LINK_NAMES

router = APIRouter(tags=["robot"], dependencies=[Watch], responses=problem_responses(401, 403))


@router.get("/robot", summary="The robot model, its joints and limits")
def get_robot(station: StationDep) -> RobotOut:
    model = station.model
    arm, tank = model.arm, model.tank
    return RobotOut(
        model_hash=model.hash,
        joint_names=list(JOINT_NAMES),
        independent_joint_names=list(INDEPENDENT_JOINT_NAMES),
        joints=joints_out(
            JOINT_NAMES,
            model.lower,
            model.upper,
            model.velocity_limits,
            model.acceleration_limits,
        ),
        independent_joints=joints_out(
            INDEPENDENT_JOINT_NAMES,
            model.independent_lower,
            model.independent_upper,
            model.independent_velocity_limits,
            model.independent_acceleration_limits,
        ),
        link_names=list(LINK_NAMES),
        link_lengths_ft=list(arm.link_lengths_ft),
        link_radii_ft=list(arm.link_radii_ft),
        z_top_ft=arm.z_top_ft,
        tank_clearance_ft=arm.tank_clearance_ft,
        self_clearance_ft=arm.self_clearance_ft,
        tank=TankOut(
            radius_ft=tank.radius_ft,
            wall_height_ft=tank.wall_height_ft,
            dome_apex_ft=tank.dome_apex_ft,
            riser_radius_ft=tank.riser_radius_ft,
            riser_top_ft=tank.riser_top_ft,
            obstacles=[asdict(o) for o in tank.obstacles],
        ),
        config=model.to_dict(),
    )
