"""Regenerate the Rerun screenshots in this folder (README "Watching a run in Rerun").

    apt-get install -y mesa-vulkan-drivers libvulkan1     # headless rendering (Mesa lavapipe)
    WGPU_BACKEND=vulkan python docs/img/make_viz_images.py

Runs station-keeping (10 s, about a minute on 2 cores), records it with a compact blueprint (the
3D scene and four of the thesis' figures) and saves the headless viewer's screenshots.
"""
import sys
import tempfile
from pathlib import Path

import rerun.blueprint as rrb

from urvm_mj import viz
from urvm_mj.experiments.registry import get
from urvm_mj.viz.recording import case_loggers
from urvm_mj.viz.screenshot import screenshots

HERE = Path(__file__).resolve().parent
PANELS = ("Fig 6.13 vehicle pose error, body frame", "Fig 6.14 s and boundary layers +-Phi: y",
          "Fig 6.15 commanded vs delivered wrench", "Fig 6.19-6.24 coupling vs thrusters and their sum: x")


def main(duration=10.0, at=1.5):
    simulate, _ = get("station-keeping").load()
    result = simulate(duration=duration, progress=False)
    _, logged, names = case_loggers(result)
    panels = dict(viz.blueprints.panels(result.name, list(result.cases), logged, ideal=result.ideal_case,
                                        names=names, info=result.info))
    bp = rrb.Blueprint(
        rrb.Horizontal(rrb.Spatial3DView(name=viz.blueprints.VIEW_3D, origin="world",
                                         eye_controls=viz.blueprints.EYE),
                       rrb.Vertical(*[viz.blueprints.plot(p, panels[p]) for p in PANELS]),
                       column_shares=[1, 1]),
        rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed"))
    with tempfile.TemporaryDirectory() as tmp:
        rrd = viz.record(result, Path(tmp) / "station-keeping.rrd", blueprint=bp)
        whole, scene = screenshots(rrd, [(at, None), (at, viz.blueprints.VIEW_3D)])
    (HERE / "rerun-station-keeping.png").write_bytes(whole)
    (HERE / "rerun-station-keeping-3d.png").write_bytes(scene)
    print(f"wrote {HERE / 'rerun-station-keeping.png'} and {HERE / 'rerun-station-keeping-3d.png'}")


if __name__ == "__main__":
    main(*(float(a) for a in sys.argv[1:]))
