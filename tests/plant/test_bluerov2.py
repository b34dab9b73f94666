"""The BlueROV2 + Reach Alpha 5 of the Hinsdale 2023 trials (mjcf/bluerov2-alpha5.xml) as a vehicle of
its own: it parses, steps on both backends, carries the numbers its derivation gives, rests where the
real vehicle rested, and passes the physics checks of the thesis vehicle (plant = controller model at
random states, energy conservation without drag and gravity)."""
from pathlib import Path

import mujoco
import numpy as np
import pytest
from file_modules import load

import urvm_mj
from urvm_mj.control.servo import JointServo
from urvm_mj.experiments import pool_replay as pr
from urvm_mj.model import URVM, ArticulatedBodyModel
from urvm_mj.resources import mjcf_path
from urvm_mj.state import euler_to_quat

MJCF = mjcf_path("bluerov2-alpha5.xml")
HERE = Path(__file__).resolve().parent
DATA = Path(pr.__file__).resolve().parent.parent / "data" / "hinsdale-2023"


derive = load(DATA / "derive_mjcf.py", "derive_mjcf")
helpers = load(HERE.parent / "model" / "model_helpers.py", "model_helpers_bluerov2")


@pytest.fixture(scope="module")
def desc():
    return URVM.from_mjcf(MJCF)


def test_parses_and_steps(desc):
    assert [l.name for l in desc.links] == ["shoulder", "upperarm", "forearm", "wrist"]
    assert [l.joint_name for l in desc.links] == list(pr.JOINT_NAMES)
    assert desc.n_thrusters == 0 and desc.density == 997.0 and desc.gravity == 9.81
    p = urvm_mj.Plant(MJCF)
    s = p.step(n=50)
    assert p.floating and p.n_joints == 4 and np.all(np.isfinite(s.nu))
    assert p.time == pytest.approx(0.05)


def test_backends_agree():
    out = {}
    for b in ("native", "python"):
        try:
            p = urvm_mj.Plant(MJCF, backend=b)
        except (RuntimeError, ValueError) as e:   # no native build on this machine
            pytest.skip(f"{b}: {e}")
        p.set_state(eta=[0, 0, 0, 0.1, -0.05, 0.3], nu=[0.05, 0, 0.02, 0.1, 0.2, -0.1], q=[0.1, 0.5, 1.2, -1],
                    qd=[0.3, -0.2, 0.1, 0.5])
        out[b] = p.step(tau=[0.1, 0.5, -0.2, 0.01], n=200)
    for k in ("eta", "nu", "q", "qd"):
        np.testing.assert_allclose(getattr(out["native"], k), getattr(out["python"], k), rtol=0, atol=1e-9)


def test_file_carries_the_derived_numbers(desc):
    """The MJCF against derive_mjcf.py (the script that turns the authors' numbers into ours)."""
    v = derive.vehicle()
    veh = desc.vehicle
    assert veh.mass == pytest.approx(v["mass"], rel=1e-10)
    np.testing.assert_allclose(veh.com, v["com"], atol=1e-11)
    np.testing.assert_allclose(veh.inertia, v["inertia"], atol=1e-9)
    assert veh.hydro.displaced_mass == pytest.approx(v["displaced_mass"], rel=1e-9)
    np.testing.assert_allclose(veh.hydro.buoyancy_center, v["cob"], atol=1e-11)
    np.testing.assert_allclose(np.diag(veh.hydro.added_mass), derive.WU_ADDED)
    Ct, rot = derive.box_drag()
    np.testing.assert_allclose(veh.hydro.drag.coef, Ct, rtol=1e-9)
    np.testing.assert_allclose(veh.hydro.drag.rot_coef, rot, rtol=1e-9)
    np.testing.assert_allclose(veh.hydro.drag.size, derive.BOX)
    links = derive.links()
    for l, (name, (pos, quat)) in zip(desc.links, derive.joints().items()):
        ref = links[name]
        assert l.name == name
        np.testing.assert_allclose(l.pos, pos, atol=1e-12)
        np.testing.assert_allclose(l.quat, quat / np.linalg.norm(quat), atol=1e-9)
        assert l.mass == pytest.approx(ref["mass"], rel=1e-10)
        np.testing.assert_allclose(l.com, ref["com"], atol=1e-10)
        np.testing.assert_allclose(l.inertia, ref["inertia"], atol=1e-12)
        np.testing.assert_allclose(l.hydro.added_mass, ref["added_mass"], atol=1e-10)
        assert l.hydro.displaced_mass == pytest.approx(ref["displaced_mass"], rel=1e-9)
        np.testing.assert_allclose(l.hydro.buoyancy_center, ref["cob"], atol=1e-10)
        d = l.hydro.drag
        a, b = ref["fromto"][:3], ref["fromto"][3:]
        np.testing.assert_allclose(d.center, (a + b) / 2, atol=1e-9)
        assert d.half_length == pytest.approx(np.linalg.norm(b - a) / 2, rel=1e-9)
        assert d.radius == derive.LINK_RADIUS and d.coef == 1.1


def test_derivation_reproduces_the_authors_totals():
    """PARAMETERS.md section 5 totals (buoyancy 151.7477 N, weight 151.7199 N for the whole UVMS)."""
    v = derive.vehicle()
    links = derive.links()
    W = v["W"] + sum(L["mass"] for L in links.values()) * derive.G
    B = v["B"] + sum(L["displaced_mass"] for L in links.values()) * derive.G
    assert W == pytest.approx(151.7199, abs=2e-4) and B == pytest.approx(151.7477, abs=2e-4)


def test_box_drag_gives_the_published_coefficients_on_the_right_components():
    """Pure surge, sway, heave, roll, pitch and yaw rates: the plant's vehicle drag is -c x|x| with
    Wu's coefficients in [X Y Z K M N] order (not on the swapped components the authors used)."""
    p = urvm_mj.Plant(MJCF, buoyancy=False, gravity=False, added_mass=False)
    for k, c in enumerate(derive.WU_QUAD):
        nu = np.zeros(6)
        nu[k] = 0.3
        p.set_state(nu=nu, q=np.zeros(4), qd=np.zeros(4))
        drag = p.hydro_wrenches()["vehicle"]["drag"]
        expect = np.zeros(6)
        expect[k] = -c * 0.09
        np.testing.assert_allclose(drag, expect, atol=1e-9 * c)


@pytest.mark.parametrize("baseline", ["baseline1", "baseline2", "baseline3"])
def test_static_equilibrium_matches_the_resting_vehicle(baseline):
    """Arm stowed, vehicle at rest: the model's equilibrium within 1 deg of the measured
    resting roll and pitch (IMU, whole record)."""
    folder = DATA / "trials"
    imu = pr.read_csv(folder, f"{baseline}_imu", ["time_secs", "w_ori", "x_ori", "y_ori", "z_ori"])
    js = pr.read_csv(folder, f"{baseline}_joint_states",
                      ["time_secs"] + [f"axis_{a}_pos" for a in pr.JOINT_AXES])
    quat = np.column_stack([imu[k] for k in ("w_ori", "x_ori", "y_ori", "z_ori")])
    measured = pr.rpy(pr.z_down(pr.quat_to_matrix(quat))).mean(axis=0)
    q = np.column_stack([js[f"axis_{a}_pos"] for a in pr.JOINT_AXES]).mean(axis=0) - pr.JOINT_OFFSETS
    eq = _equilibrium_rp(q)
    err = np.degrees(eq - measured[:2])
    print(f"{baseline}: model roll/pitch {np.degrees(eq)}, measured {np.degrees(measured[:2])} deg")
    assert np.all(np.abs(err) < 1.0), err


def _equilibrium_rp(q):
    """The equilibrium as our ZYX roll and pitch (yaw 0)."""
    m = mujoco.MjModel.from_xml_path(str(MJCF))
    d = mujoco.MjData(m)
    desc = URVM.from_mjcf(MJCF)
    hyd = {b.name: b.hydro for b in [desc.vehicle, *desc.links]}

    def moment(x):
        d.qpos[:3] = 0
        d.qpos[3:7] = euler_to_quat(np.array([x[0], x[1], 0.0]))
        d.qpos[7:] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        com = d.subtree_com[1]
        M = np.zeros(3)
        for b in range(1, m.nbody):
            h = hyd[mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b)]
            cb = d.xpos[b] + d.xmat[b].reshape(3, 3) @ h.buoyancy_center
            M += np.cross(d.xipos[b] - com, [0, 0, m.body_mass[b] * m.opt.gravity[2]])
            M += np.cross(cb - com, [0, 0, -h.displaced_mass * m.opt.gravity[2]])
        return M[:2]

    x = np.zeros(2)
    for _ in range(30):
        f = moment(x)
        if np.max(np.abs(f)) < 1e-12:
            break
        J = np.column_stack([(moment(x + e) - f) / 1e-7 for e in np.eye(2) * 1e-7])
        x = x - np.linalg.solve(J, f)
    assert np.max(np.abs(moment(x))) < 1e-9
    return x


def test_plant_rests_at_the_static_equilibrium():
    """The plant, released at the hydrostatic equilibrium with the arm held by the servo, stays there
    (its own gravity, buoyancy and added mass agree with the independent static balance)."""
    q = np.array([3.10, 0.078, 0.027, 1.61]) - pr.JOINT_OFFSETS      # stowed (baseline recordings)
    eq = _equilibrium_rp(q)
    p = urvm_mj.Plant(MJCF)
    p.set_state(eta=[0, 0, 0, eq[0], eq[1], 0.0], q=q)
    servo = JointServo.tuned(pr.joint_inertia(MJCF, q), 10.0, pr.TORQUE_LIMITS, dt=p.timestep)
    for _ in range(3000):
        s = p.state
        p.step(tau=servo.torque(s.q, s.qd, q))
    drift = np.degrees(p.state.eta[3:5] - eq)
    assert np.all(np.abs(drift) < 0.1), drift
    # and the balance is not trivially anywhere: rolled 5 deg more, the vehicle rolls back (restoring
    # stiffness ~3.8 N m/rad over a roll inertia ~0.4 kg m^2 with added mass: ~0.5-1 rad/s^2)
    p.set_state(eta=[0, 0, 0, eq[0] + np.radians(5), eq[1], 0.0], nu=np.zeros(6), q=q, qd=np.zeros(4))
    assert p.accelerations(tau=servo.torque(q, np.zeros(4), q)).nu_dot[3] < -0.3


def test_plant_matches_the_controller_model_at_random_states(desc):
    model = ArticulatedBodyModel(desc)
    helpers.assert_model_matches_plant(model, helpers.make_plant(MJCF), np.random.default_rng(13), 60,
                                       ("nu_dot", "qdd"), 1e-8)


@pytest.mark.slow
def test_energy_is_conserved_without_drag_and_gravity():
    p = urvm_mj.Plant(MJCF, drag=False, buoyancy=False, gravity=False)
    p.set_state(nu=[0.1, -0.05, 0.08, 0.3, -0.4, 0.5], q=[0.3, 1.2, 0.8, -1.0], qd=[1.0, -1.5, 2.0, 3.0])
    e0 = p.kinetic_energy()
    drift = 0.0
    for _ in range(20):
        p.step(n=100)
        drift = max(drift, abs(p.kinetic_energy() - e0) / e0)
    assert drift <= 1e-8
    assert np.linalg.norm(p.state.qd - [1.0, -1.5, 2.0, 3.0]) > 0.1   # the arm and vehicle exchanged energy
