"""Write ``murkit-layout.json``: the Foxglove layout shipped for ``--live`` and ``run.mcap`` (foxglove-sdk's builder).

Run ``python docs/foxglove/make_layout.py [MODULE ...]`` (default: ``v1 v2``, the demo's vehicles) and import
the file in Foxglove (Layouts, Import from file). Panels: a 3-D view on the ENU ``world`` frame with the scene
(hulls, welds, camera cones) and the transforms; plots of each module's surge and
sway speed (m/s, FRD body axes, ``/<m>/odom_ned``) and yaw rate (rad/s); the events log.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import foxglove.layouts as fl


def layout(modules: list[str]) -> fl.Layout:
    """The layout for the given module names."""
    three_d = fl.ThreeDeePanel(
        title="murkit: world (ENU)",
        config=fl.ThreeDeeConfig(
            follow_tf="world",
            fixed_frame="world",
            topics={"/scene": fl.BaseRendererSceneUpdateTopicSettings(visible=True)},
            layers={"grid": fl.BaseRendererGridLayerSettings(frame_id="world")},
        ),
    )

    def plot(title: str, field: str) -> fl.PlotPanel:
        series = [
            fl.PlotSeries(value=f"/{m}/odom_ned.twist.twist.{field}", label=m, timestamp_method="headerStamp")
            for m in modules
        ]
        return fl.PlotPanel(title=title, config=fl.PlotConfig(paths=series))

    plots = fl.SplitContainer(
        direction="column",
        items=[
            fl.SplitItem(content=plot("surge speed u (m/s)", "linear.x")),
            fl.SplitItem(content=plot("sway speed v (m/s)", "linear.y")),
            fl.SplitItem(content=plot("yaw rate r (rad/s)", "angular.z")),
            fl.SplitItem(content=fl.LogPanel(title="events /events")),
        ],
    )
    return fl.Layout(
        content=fl.SplitContainer(
            direction="row",
            items=[fl.SplitItem(proportion=3, content=three_d), fl.SplitItem(proportion=2, content=plots)],
        )
    )


if __name__ == "__main__":
    names = sys.argv[1:] or ["v1", "v2"]
    path = Path(__file__).with_name("murkit-layout.json")
    text = json.dumps(json.loads(layout(names).to_json()), indent=2)
    path.write_text(text + "\n", encoding="utf-8")
    print(f"wrote {path}")
