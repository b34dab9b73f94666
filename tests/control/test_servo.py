"""The joint position servo (urvm_mj.control.servo): its law, its torque limits and anti-windup, its
refusals, and its tracking on the plant: against the exact sampled-data response of a single inertia
and on the free-floating BlueROV2 + Alpha 5."""
import numpy as np
import pytest

import urvm_mj
from urvm_mj.control.servo import JointServo
from urvm_mj.resources import mjcf_path

# one hinge, one dry link (mass 0.5 kg at 0.1 m, Izz 0.002 about its CoM) on a welded, dry vehicle
PENDULUM = """<mujoco><option gravity="0 0 0" timestep="0.001" integrator="RK4"/>
<worldbody><body name="base"><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>
  <body name="link"><joint name="j" type="hinge" axis="0 0 1"/>
    <inertial pos="0.1 0 0" mass="0.5" diaginertia="0.001 0.002 0.002"/></body></body></worldbody>
<custom><numeric name="urvm:base:dry" data="1"/><numeric name="urvm:link:dry" data="1"/></custom></mujoco>"""
PENDULUM_INERTIA = 0.002 + 0.5 * 0.1 ** 2


def test_law_by_hand():
    s = JointServo([2.0, 3.0], [0.5, 0.1], [10.0, 10.0], ki=[4.0, 0.0], dt=0.01)
    tau = s.torque([0.1, -0.2], [0.3, 0.0], [0.2, 0.0], [0.0, 1.0])
    e = np.array([0.1, 0.2])
    expect = np.array([2.0, 3.0]) * e + np.array([0.5, 0.1]) * (np.array([0.0, 1.0]) - [0.3, 0.0]) \
        + np.array([4.0, 0.0]) * e * 0.01
    np.testing.assert_allclose(tau, expect, rtol=1e-15)
    np.testing.assert_allclose(s.integral, e * 0.01)
    s.reset()
    assert np.all(s.integral == 0)


def test_step_matches_the_exact_sampled_response_of_an_inertia():
    """On a single inertia the plant with the servo (torque held over each 1 ms step) must follow the
    exact zero-order-hold recursion x+ = A x + B tau, and be close to the continuous critically
    damped design 1 - (1 + w t) exp(-w t)."""
    p = urvm_mj.Plant(PENDULUM)
    assert not p.floating and p.n_joints == 1
    dt, f, step = p.timestep, 5.0, 0.4
    servo = JointServo.tuned([PENDULUM_INERTIA], f, [100.0], dt=dt, integral=False)
    ref_servo = JointServo.tuned([PENDULUM_INERTIA], f, [100.0], dt=dt, integral=False)
    A = np.array([[1.0, dt], [0.0, 1.0]])
    B = np.array([dt ** 2 / 2, dt]) / PENDULUM_INERTIA
    x = np.zeros(2)
    qs, xs = [], []
    for _ in range(1000):
        s = p.state
        p.step(tau=servo.torque(s.q, s.qd, [step]))
        x = A @ x + B * ref_servo.torque([x[0]], [x[1]], [step])[0]
        qs.append(p.state.q[0]); xs.append(x[0])
    np.testing.assert_allclose(qs, xs, rtol=0, atol=1e-9)
    w = 2 * np.pi * f
    t = dt * np.arange(1, 1001)
    design = step * (1 - (1 + w * t) * np.exp(-w * t))
    assert np.max(np.abs(np.array(qs) - design)) < 0.02 * step
    assert abs(qs[-1] - step) < 1e-4 * step and max(qs) < 1.01 * step   # settled, no real overshoot


def test_torque_limits_respected_and_no_windup():
    p = urvm_mj.Plant(PENDULUM)
    servo = JointServo.tuned([PENDULUM_INERTIA], 5.0, [0.02], dt=p.timestep)
    taus, wind = [], []
    for _ in range(6000):
        s = p.state
        taus.append(servo.torque(s.q, s.qd, [1.0])[0])
        wind.append(abs(servo.ki[0] * servo.integral[0]))
        p.step(tau=[taus[-1]])
    taus = np.array(taus)
    assert np.max(np.abs(taus)) <= 0.02 and np.max(taus) == 0.02    # saturated, never beyond
    # conditional integration: the integral term never exceeds the limit while saturated, and the
    # saturated loop (it overshoots: bang-bang for ~5 s) still settles on the target
    assert max(wind) <= 0.02 + 1e-12
    q = p.state.q[0]
    assert abs(q - 1.0) < 1e-3, q


def test_tracks_a_sine_on_the_free_floating_bluerov2():
    mjcf = mjcf_path("bluerov2-alpha5.xml")
    p = urvm_mj.Plant(mjcf)
    q0 = np.array([0.0, 1.2, 1.0, -1.0])
    amp, f = np.array([0.4, 0.3, 0.3, 0.5]), 0.25
    from urvm_mj.experiments.pool_replay import TORQUE_LIMITS, joint_inertia
    servo = JointServo.tuned(joint_inertia(mjcf, q0), 10.0, TORQUE_LIMITS, dt=p.timestep)
    p.set_state(q=q0, qd=amp * 2 * np.pi * f)
    err, tau_max = [], 0.0
    for k in range(4000):
        t = k * p.timestep
        ref = q0 + amp * np.sin(2 * np.pi * f * t)
        s = p.state
        tau = servo.torque(s.q, s.qd, ref, amp * 2 * np.pi * f * np.cos(2 * np.pi * f * t))
        tau_max = max(tau_max, float(np.max(np.abs(tau) / TORQUE_LIMITS)))
        p.step(tau=tau)
        if t > 1.0:
            err.append(p.state.q - (q0 + amp * np.sin(2 * np.pi * f * (t + p.timestep))))
    rms = np.degrees(np.sqrt(np.mean(np.square(err), axis=0)))
    assert np.all(rms < 0.3), rms
    assert tau_max <= 1.0
    assert np.max(np.abs(p.state.eta[3:5])) > 1e-3     # the arm moved the free vehicle


@pytest.mark.parametrize("kwargs, words", [
    (dict(kp=[-1.0], kd=[0.1], tau_max=[1.0]), "kp"),
    (dict(kp=[1.0], kd=[np.nan], tau_max=[1.0]), "kd"),
    (dict(kp=[1.0, 2.0], kd=[0.1], tau_max=[1.0, 1.0]), "kd"),
    (dict(kp=[1.0], kd=[0.1], tau_max=[0.0]), "tau_max"),
    (dict(kp=[1.0], kd=[0.1], tau_max=[1.0], ki=[-2.0]), "ki"),
    (dict(kp=[0.0, 0.0], kd=[0.1, 0.1], tau_max=[1.0, 1.0]), "position gain"),
    (dict(kp="1", kd=[0.1], tau_max=[1.0]), "kp"),
])
def test_bad_gains_refused(kwargs, words):
    with pytest.raises(ValueError, match=words):
        JointServo(dt=0.001, **kwargs)


def test_bad_design_and_inputs_refused():
    with pytest.raises(ValueError, match="dt"):
        JointServo([1.0], [0.1], [1.0], dt=0.0)
    with pytest.raises(ValueError, match="too high"):
        JointServo.tuned([0.01], 100.0, [1.0], dt=0.001)
    with pytest.raises(ValueError, match="inertia"):
        JointServo.tuned([0.0], 5.0, [1.0], dt=0.001)
    s = JointServo([1.0, 1.0], [0.1, 0.1], [1.0, 1.0], dt=0.001)
    with pytest.raises(ValueError, match="q_ref"):
        s.torque([0, 0], [0, 0], [0.0])
    with pytest.raises(ValueError, match="qd "):
        s.torque([0, 0], [0, np.inf], [0, 0])
