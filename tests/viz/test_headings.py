"""The released vehicle of station-keeping turns through psi = +-pi at 2.7 s: its heading must be
drawn continuous (no jump > pi between samples) in the figures and in the Rerun recording, and be
the recorded (wrapped) angle plus whole turns."""
import importlib

import numpy as np
import pytest

from urvm_mj import viz
from urvm_mj.records import Unwrap, unwrapped


def _wrap(a):
    return np.mod(a + np.pi, 2 * np.pi) - np.pi


def _same_angle(drawn, raw):
    np.testing.assert_allclose(_wrap(np.asarray(drawn) - raw), 0.0, atol=1e-9)


@pytest.fixture(scope="module")
def station_keeping():
    sk = importlib.import_module("urvm_mj.experiments.station_keeping")
    return sk, sk.simulate(duration=3.0, progress=False)


@pytest.fixture(scope="module")
def released(station_keeping):
    c = station_keeping[1].cases["released"]
    # the premise: the recorded angles wrap (else this file tests nothing)
    assert np.max(np.abs(np.diff(c["error_body"][:, 5]))) > np.pi
    assert np.max(np.abs(np.diff(c["eta"][:, 5]))) > np.pi
    return c


class _Capture:
    """pyplot, remembering each figure's axes (title, y data of every line) when it is closed."""

    def __init__(self):
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        self._plt, self.axes = plt, []

    def __getattr__(self, name):
        return getattr(self._plt, name)

    def close(self, fig):
        self.axes += [(a.get_title(), [ln.get_ydata() for ln in a.lines]) for a in fig.axes]
        self._plt.close(fig)


def test_fig6_13_draws_the_released_heading_continuous(station_keeping, released, tmp_path):
    sk, result = station_keeping
    plt = _Capture()
    sk.figures(result, tmp_path, plt)
    lines = [ls for title, ls in plt.axes if title == "Fig 6.13 vehicle error in the body frame, released"]
    assert len(lines) == 1
    psi = lines[0][list(result.info["dofs"]).index("psi")]
    assert np.max(np.abs(np.diff(psi))) < np.pi
    _same_angle(psi, released["error_body"][:, 5])


def test_recording_draws_the_released_heading_continuous(station_keeping, released, tmp_path, read):
    _, result = station_keeping
    rrd = viz.record(result, tmp_path / "recording.rrd")
    rec = read(rrd)
    for name in ("eta", "error_body"):
        ts, vals = rec.column(f"/series/released/{name}/psi", "Scalars:scalars")
        psi = np.array(vals)[:, 0]
        np.testing.assert_allclose(ts, released["t"], rtol=0, atol=2e-9)   # the samples, in order
        assert np.max(np.abs(np.diff(psi))) < np.pi, name
        _same_angle(psi, released[name][:, 5])


def test_unwrap_carries_across_slices_and_leaves_the_rest_alone(released):
    eb = released["error_body"]
    u = Unwrap()
    parts = [u("error_body", eb[i:i + 37]) for i in range(0, len(eb), 37)]
    np.testing.assert_array_equal(np.vstack(parts), unwrapped("error_body", eb))
    np.testing.assert_array_equal(unwrapped("error_body", eb)[:, :3], eb[:, :3])   # positions untouched
    nu = released["nu"]
    assert unwrapped("nu", nu) is nu                       # not an angle series
    calm = eb[: np.argmax(np.abs(np.diff(eb[:, 5])) > np.pi)]
    np.testing.assert_array_equal(unwrapped("error_body", calm), calm)   # no wrap: bit-identical
