"""The recording in the real Rerun viewer (headless): the picture is not blank and shows the hull."""
import io

import numpy as np
import pytest

from urvm_mj import viz
from urvm_mj.viz.screenshot import screenshots, vulkan_available

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not vulkan_available(),
                       reason="no Vulkan driver: apt-get install -y mesa-vulkan-drivers "
                                                      "libvulkan1 (and WGPU_BACKEND=vulkan)"),
]

HULL = np.array([0.95, 0.75, 0.1])       # mjcf/urvm.xml hull rgba


def _png(data):
    from PIL import Image
    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB")).astype(float) / 255


def hull_pixels(img):
    """Pixels whose colour is the hull's under some shading: same hue, same channel ratios."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    ratio_g = g / np.maximum(r, 1e-6)
    ratio_b = b / np.maximum(r, 1e-6)
    return (r > 0.35) & (np.abs(ratio_g - HULL[1] / HULL[0]) < 0.12) & (ratio_b < 0.3)


def test_viewer_renders_the_vehicle(tmp_path, mobile):
    rrd = viz.record(mobile, tmp_path / "recording.rrd")
    whole, scene = screenshots(rrd, [(0.15, None), (0.15, "URVM (world frame, z down)")])
    img, img3d = _png(whole), _png(scene)
    assert img.shape[0] > 100 and img.shape[1] > 100
    assert img.std() > 0.05                               # not a blank (uniform) picture
    n = hull_pixels(img3d).sum()
    assert n > 0.01 * img3d.shape[0] * img3d.shape[1], f"hull colour on only {n} pixels"
    # and the colour test is not trivially true: a screenshot of the plots alone has no hull
    assert hull_pixels(img[:, int(0.6 * img.shape[1]):]).sum() < 0.2 * n
