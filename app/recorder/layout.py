"""The Foxglove layout that opens a recording (or `emma serve --foxglove`) ready to read:
the arm and the tank in 3-D, the joints' angles and velocities plotted, the stops and
faults in a log, the state and the audit records as they were.

Built with foxglove-sdk's own layout classes (`foxglove.layouts`), not written by hand;
`docs/foxglove-layout.json` is this layout (`python -m app.recorder.layout > FILE`), and a
test checks that the two agree. Foxglove: Layouts → Import from file.
"""

from __future__ import annotations

import json

import foxglove.layouts as fl

from app.recorder.channels import AUDIT, COMMANDED, LOG, MEASURED, SCENE, STATE, TF
from app.recorder.scene import TCP_FRAME, WORLD_FRAME
from emma.arm.spec import JOINT_NAMES


def _joint_plot(title: str, topic: str, field: str) -> fl.PlotPanel:
    series = [
        fl.PlotSeries(value=f"{topic}.joints[{k}].{field}", label=name, enabled=True)
        for k, name in enumerate(JOINT_NAMES)
    ]
    return fl.PlotPanel(
        title=title,
        config=fl.PlotConfig(paths=series, show_legend=True, legend_display="left", is_synced=True),
    )


def foxglove_layout() -> fl.Layout:
    """The layout: 3-D on the left; plots, log, state and audit on the right."""
    three_d = fl.ThreeDeePanel(
        title="Arm and tank (tank frame, metres)",
        config=fl.ThreeDeeConfig(
            topics={SCENE: fl.BaseRendererSceneUpdateTopicSettings(visible=True)},
            fixed_frame=WORLD_FRAME,
            follow_tf=TCP_FRAME,
            follow_mode="follow-none",
        ),
    )
    plots = fl.TabContainer(
        tabs=[
            fl.TabItem(
                title="angles", content=_joint_plot("Joint angles (rad)", MEASURED, "position")
            ),
            fl.TabItem(
                title="velocities",
                content=_joint_plot("Joint velocities (rad/s)", MEASURED, "velocity"),
            ),
            fl.TabItem(
                title="commanded",
                content=_joint_plot("Commanded angles (rad)", COMMANDED, "position"),
            ),
        ]
    )
    log = fl.LogPanel(title="Stops, faults, refusals", config=fl.LogConfig(topic_to_render=LOG))
    records = fl.TabContainer(
        tabs=[
            fl.TabItem(
                title="state",
                content=fl.RawMessagesPanel(config=fl.RawMessagesConfig(topic_path=STATE)),
            ),
            fl.TabItem(
                title="audit",
                content=fl.RawMessagesPanel(config=fl.RawMessagesConfig(topic_path=AUDIT)),
            ),
            fl.TabItem(
                title="frames",
                content=fl.RawMessagesPanel(config=fl.RawMessagesConfig(topic_path=TF)),
            ),
        ]
    )
    right = fl.SplitContainer(
        direction="column",
        items=[
            fl.SplitItem(proportion=2, content=plots),
            fl.SplitItem(proportion=1, content=log),
            fl.SplitItem(proportion=1, content=records),
        ],
    )
    return fl.Layout(
        content=fl.SplitContainer(
            direction="row",
            items=[
                fl.SplitItem(proportion=3, content=three_d),
                fl.SplitItem(proportion=2, content=right),
            ],
        )
    )


def layout_json() -> str:
    """The layout as Foxglove imports it (what docs/foxglove-layout.json holds)."""
    return json.dumps(json.loads(foxglove_layout().to_json()), indent=1) + "\n"


if __name__ == "__main__":
    print(layout_json(), end="")

__all__ = ["foxglove_layout", "layout_json"]
