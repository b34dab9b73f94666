"""MuJoCo's own viewer on the wet URVM: ``python -m urvm_mj.native.viewer [MJCF] [--current vx vy vz]``.

Loads the urvm.hydro plugin into MuJoCo, opens ``mjcf/urvm-native.xml`` (or any MJCF that declares
the plugin) and hands it to ``mujoco.viewer``. The thruster actuators' sliders are armature
voltages; the current (world frame, m/s) is written into the data's plugin inputs.
"""
import argparse

import mujoco
from mujoco import viewer  # a name of its own: `import mujoco.viewer` here would shadow mujoco

from ..resources import mjcf_path
from . import load, set_current


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m urvm_mj.native.viewer", description=__doc__.splitlines()[0])
    ap.add_argument("mjcf", nargs="?", default=None, help="MJCF declaring the urvm.hydro plugin "
                    "(default: the shipped mjcf/urvm-native.xml)")
    ap.add_argument("--current", nargs=3, type=float, metavar=("VX", "VY", "VZ"), default=(0.0, 0.0, 0.0),
                    help="constant world-frame current, m/s")
    args = ap.parse_args(argv)
    load()
    path = args.mjcf or str(mjcf_path("urvm-native.xml"))
    m = mujoco.MjModel.from_xml_path(path)
    d = mujoco.MjData(m)
    set_current(m, d, args.current)
    viewer.launch(m, d)


if __name__ == "__main__":
    main()
