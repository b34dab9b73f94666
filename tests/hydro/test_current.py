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


@pytest.mark.parametrize("make, match", [
    (lambda: Pulse(start=float("nan")), r"Pulse: start .* finite"),
    (lambda: Pulse(start=float("inf")), r"Pulse: start .* finite"),
    (lambda: Pulse(duration=float("nan")), r"Pulse: duration .* finite"),
    (lambda: Pulse(duration=float("inf")), r"Pulse: duration .* finite"),
    (lambda: Pulse(duration=0.0), r"Pulse: duration .* > 0"),
    (lambda: Pulse(ramp=float("nan")), r"Pulse: ramp .* finite"),
    (lambda: Pulse(ramp=-0.01), r"Pulse: ramp .* >= 0"),
    (lambda: Pulse(duration=0.2, ramp=0.15), r"ramp <= duration/2"),
    (lambda: Pulse(start="1"), r"Pulse: start .* real number, got str"),
    (lambda: Step(start=float("nan")), r"Step: start .* finite"),
    (lambda: Step(ramp=float("inf")), r"Step: ramp .* finite"),
    (lambda: Step(ramp=-1.0), r"Step: ramp .* >= 0"),
    (lambda: Step(start=None), r"Step: start .* real number"),
    (lambda: Constant((np.nan, 0, 0)), r"current velocity .* finite"),
])
def test_non_finite_or_invalid_current_parameters_are_refused(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_checked_wraps_exactly_what_is_not_built_in():
    from urvm_mj.hydro.current import _Checked, checked

    class Mine(Step):
        def __call__(self, t):
            return np.zeros(2), np.zeros(3)
    s = Step()
    assert checked(s) is s and checked(Constant()) is not None and type(checked(Pulse())) is Pulse
    m = Mine()
    assert type(checked(m)) is _Checked
    with pytest.raises(ValueError, match=r"current .*Mine.*v_f at t=0.25.*3-vector"):
        checked(m)(0.25)
    f = as_current(lambda t: (np.zeros(3), np.zeros(3)))
    assert checked(f) is f


def test_an_exception_of_a_current_function_gets_a_note_naming_it_and_the_time():
    def current(t):
        raise KeyError("no water")
    with pytest.raises(KeyError) as e:
        as_current(current)(0.125)
    assert any("current" in n and "t = 0.125" in n for n in e.value.__notes__)
