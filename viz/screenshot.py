"""Screenshots of a recording in the real Rerun viewer, headless (tests, README images).

Needs a Vulkan driver: on Debian ``apt-get install -y mesa-vulkan-drivers libvulkan1`` (Mesa's
lavapipe software rasterizer) and ``WGPU_BACKEND=vulkan``.
"""
import argparse
import glob
import os
import socket
import time

import rerun as rr

from .sinks import viewer_executable
from .time_series import TIMELINE


def vulkan_available():
    """Whether a Vulkan ICD (e.g. Mesa's lavapipe) is installed, so a headless viewer can render."""
    dirs = ("/usr/share/vulkan/icd.d", "/etc/vulkan/icd.d", "/usr/local/share/vulkan/icd.d")
    return any(glob.glob(os.path.join(d, "*.json")) for d in dirs)


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def screenshots(rrd, shots, *, timeline=TIMELINE, settle=1.5):
    """Open ``rrd`` in a headless viewer; ``shots`` = [(sim time in s or None, view name or None)];
    returns one PNG (bytes) per shot. A view name selects one view of the blueprint."""
    os.environ.setdefault("WGPU_BACKEND", "vulkan")
    exe = viewer_executable()
    if exe is None:
        raise RuntimeError("no `rerun` viewer executable (pip install rerun-sdk puts one next to python)")
    viewer = rr.experimental.ViewerClient.spawn(headless=True, port=_free_port(), executable_path=exe,
                                                hide_welcome_screen=True)
    try:
        viewer.open(str(rrd))
        views = {v.name: v.view_id for v in viewer.get_state().views}
        out = []
        for t, view in shots:
            if t is not None:
                viewer.set_time(timeline, duration=t, play_state="paused")
            time.sleep(settle)       # chunks are fetched on demand after open: let the views fill
            if view is not None and view not in views:
                raise KeyError(f"no view {view!r} in the blueprint; views: {sorted(views)}")
            out.append(viewer.take_screenshot(views[view] if view else None))
        return out
    finally:
        viewer.quit()


def main(argv=None):
    """``python -m urvm_mj.viz.screenshot RRD OUT.png [--time T] [--view NAME]``"""
    ap = argparse.ArgumentParser(prog="python -m urvm_mj.viz.screenshot", description=main.__doc__)
    ap.add_argument("rrd")
    ap.add_argument("png")
    ap.add_argument("--time", type=float, default=None, help="sim_time (s) to show")
    ap.add_argument("--view", default=None,
                    help="one view of the blueprint, by name (default: the whole viewer)")
    a = ap.parse_args(argv)
    png, = screenshots(a.rrd, [(a.time, a.view)])
    with open(a.png, "wb") as f:
        f.write(png)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
