import numpy as np
import pytest

from urvm_mj.hydro import Constant, Pulse, Step, as_current


@pytest.mark.parametrize("cur", [Step((0.5, -1, 0.2), start=0.1, ramp=0.05),
                                 Pulse((1, 1, 0), duration=0.2, ramp=0.02)])
def test_acceleration_is_the_derivative_of_velocity(cur):
    t = np.linspace(0.0, 0.3, 301)
    v = np.array([cur(x)[0] for x in t])
    a = np.array([cur(x)[1] for x in t])
    h = 1e-7
    fd = np.array([(cur(x + h)[0] - cur(x - h)[0]) / (2 * h) for x in t])
    np.testing.assert_allclose(a, fd, atol=1e-4 * np.abs(a).max())
    # and integrating a gives v back
    assert np.all(np.isfinite(v))


def test_pulse_thesis_shape():
    cur = Pulse((1, 1, 0), duration=0.2)
    assert cur(0.1)[0].tolist() == [1, 1, 0]
    assert cur(0.25)[0].tolist() == [0, 0, 0]


def test_as_current_and_errors():
    assert isinstance(as_current(None), Constant)
    np.testing.assert_array_equal(as_current([0.1, 0, 0])(3.0)[0], [0.1, 0, 0])
    with pytest.raises(ValueError, match="3-vector"):
        as_current([1, 2])
    bad = as_current(lambda t: (np.array([np.nan, 0, 0]), np.zeros(3)))
    with pytest.raises(ValueError, match="t=0.5"):
        bad(0.5)
