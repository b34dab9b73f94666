"""Other descriptions written with ``to_mjcf`` and loaded by the Plant: prismatic joints, DH
offsets, an off-centre vehicle CoM, full (coupled) added-mass matrices, long chains."""

import numpy as np
import pytest
from model_helpers import (
    assert_close,
    make_plant,
    model_and_plant,
    random_inputs,
    random_state,
)

from urvm_mj.model import (
    URVM,
    ArticulatedBodyModel,
    CylinderDrag,
    Hydro,
    Thruster,
    Vehicle,
    dense_forward_dynamics,
    rnea,
)

REL = 1e-8


def _spd(rng, n, scale):
    A = rng.normal(size=(n, n))
    return scale * (A @ A.T / n + 0.1 * np.eye(n))


def prismatic_urvm():
    """R-P-R-P arm with DH offsets on every row (alpha, a, d, theta all non-zero somewhere)."""
    dh = [
        [0.0, 0.298, 0.05, 0.3],
        [-np.pi / 2, 0.2, 0.1, 0.0],
        [np.pi / 3, 0.25, -0.04, -0.7],
        [np.pi / 2, 0.1, 0.2, 0.5],
    ]
    return URVM.from_dh(
        dh,
        ["revolute", "prismatic", "revolute", "prismatic"],
        mass=[1.0, 0.8, 1.2, 0.5],
        com=[(0.11, 0, 0), (0.05, 0.01, -0.02), (0.1, 0, 0.01), (0, 0, 0.05)],
        inertia=[
            (0.000535, 0.0016, 0.0016),
            (0.002, 0.003, 0.0025),
            (0.001, 0.002, 0.0022),
            (0.0008, 0.0009, 0.0004),
        ],
        hydro=Hydro(
            added_mass=(0.02, 0.1078, 0.1078, 0.0003, 0.0017, 0.0017),
            displaced_mass=0.9,
            buoyancy_center=(0.1, 0.0, 0.01),
            drag=CylinderDrag(center=(0.12, 0, 0), axis=(1, 0, 0), half_length=0.12, radius=0.03, coef=1.1),
        ),
        end_effector=(0.15, 0.02, 0.0),
    )


def offset_urvm():
    """Vehicle CoM off its frame origin, full 6x6 added mass on every body, a dry link, a tilted thruster."""
    rng = np.random.default_rng(0)
    base = URVM.thesis()
    v = base.vehicle
    vehicle = Vehicle(
        mass=30.0,
        inertia=np.array([[0.5, 0.02, -0.01], [0.02, 0.9, 0.03], [-0.01, 0.03, 1.2]]),
        com=(0.02, -0.01, 0.03),
        hydro=Hydro(
            added_mass=_spd(rng, 6, 10.0),
            displaced_mass=31.0,
            buoyancy_center=(0.01, 0, -0.03),
            drag=v.hydro.drag,
        ),
    )
    links = list(base.links)
    links[0] = type(links[0])(
        **{
            **links[0].__dict__,
            "hydro": Hydro(
                added_mass=_spd(rng, 6, 0.05),
                displaced_mass=1.1,
                buoyancy_center=(0.1, 0.01, 0),
                drag=links[0].hydro.drag,
            ),
        }
    )
    links[2] = type(links[2])(**{**links[2].__dict__, "hydro": None})
    thr = base.thrusters + (Thruster("heave", (0.1, 0.05, -0.05), (0.2, 0.3, 1.0)),)
    return URVM(vehicle=vehicle, links=tuple(links), thrusters=thr, end_effector=base.end_effector)


def box_link_urvm():
    """A link whose drag body is a box (box drag is not only for vehicles)."""
    from dataclasses import replace

    from urvm_mj.model import BoxDrag

    d = URVM.thesis()
    box = Hydro(
        added_mass=np.diag([0.1, 0.2, 0.3, 0.01, 0.02, 0.03]),
        displaced_mass=0.9,
        buoyancy_center=(0.05, 0, 0),
        drag=BoxDrag(
            size=(0.2, 0.1, 0.05), area=(0.005, 0.01, 0.02), coef=(1, 1.1, 1.2), rot_coef=np.ones((3, 3))
        ),
    )
    return replace(d, links=(d.links[0], replace(d.links[1], hydro=box), d.links[2]))


CASES = {
    "prismatic": prismatic_urvm,
    "offset": offset_urvm,
    "boxlink": box_link_urvm,
    "chain6": lambda: URVM.serial_chain(6, joint_types=["revolute", "prismatic"] * 3),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_description_matches_its_mjcf_in_the_plant(case):
    desc = CASES[case]()
    n, h = desc.n_joints, desc.n_thrusters
    prismatic = [i for i, l in enumerate(desc.links) if l.joint == "prismatic"]
    rng = np.random.default_rng(11)
    xml = desc.to_mjcf()
    for mode in ("wet", "dry", "fixed"):
        plant = make_plant(
            xml,
            fixed_base=(mode == "fixed"),
            **({} if mode != "dry" else dict(added_mass=False, drag=False, buoyancy=False, thrusters=False)),
        )
        model = ArticulatedBodyModel(desc.dry() if mode == "dry" else desc, fixed_base=(mode == "fixed"))
        for k in range(25):
            s = random_state(rng, n, h, fixed_base=(mode == "fixed"), prismatic=prismatic)
            tau, volt, wrench, cur = random_inputs(rng, n, h)
            if mode == "dry":
                volt, cur = None, (np.zeros(3), np.zeros(3))
            if mode == "fixed":
                wrench = None
            out, ref = model_and_plant(model, plant, s, tau, volt, wrench, cur)
            names = ("nu_dot", "qdd") + (("omega_dot", "ua_dot") if mode != "dry" else ())
            for name in names:
                assert_close(getattr(out, name), getattr(ref, name), REL, f"{case} {mode} state {k} {name}")
            if mode != "dry":
                assert_close(
                    out.coupling_wrench, plant.coupling_wrench(), REL, f"{case} {mode} state {k} coupling"
                )
            # frames: every link body and the end effector
            frames = model.frames(s)
            for i in range(1, n + 1):
                b = plant.model.body(desc.links[i - 1].name).id
                np.testing.assert_allclose(frames[i][1], plant.data.xpos[b], atol=1e-12)
                np.testing.assert_allclose(frames[i][0], plant.data.xmat[b].reshape(3, 3), atol=1e-12)
            np.testing.assert_allclose(frames[-1][1], plant.end_effector(), atol=1e-12)


@pytest.mark.parametrize("case", sorted(CASES) + ["thesis"])
@pytest.mark.parametrize("fixed", [False, True])
def test_rnea_inverts_aba_and_dense_solve_agrees(case, fixed):
    desc = URVM.thesis() if case == "thesis" else CASES[case]()
    model = ArticulatedBodyModel(desc, fixed_base=fixed)
    n, h = desc.n_joints, desc.n_thrusters
    rng = np.random.default_rng(12)
    for _ in range(20):
        s = random_state(rng, n, h, fixed_base=fixed)
        tau, volt, wrench, cur = random_inputs(rng, n, h)
        ee = rng.normal(scale=2.0, size=6)
        out = model.forward_dynamics(s, tau=tau, voltage=volt, wrench=wrench, current=cur, ee_wrench=ee)
        inv = rnea(model.model, model.data, s, out.nu_dot, out.qdd, current=cur, ee_wrench=ee)
        assert_close(inv.tau, tau, 1e-10, f"{case} rnea tau")
        assert_close(inv.coupling_wrench, out.coupling_wrench, 1e-10, f"{case} rnea coupling")
        if not fixed:
            assert_close(inv.wrench, wrench + desc.thruster_map() @ out.thrust, 1e-10, f"{case} rnea wrench")
        arm = rnea(
            model.model,
            model.data,
            s,
            out.nu_dot,
            out.qdd,
            current=cur,
            ee_wrench=ee,
            base_only_reaction=True,
        )
        assert arm.wrench is None
        assert_close(arm.coupling_wrench, out.coupling_wrench, 1e-10, f"{case} base-only coupling")
        dense = dense_forward_dynamics(
            model.model, model.data, s, tau=tau, voltage=volt, wrench=wrench, current=cur
        )
        out0 = model.forward_dynamics(s, tau=tau, voltage=volt, wrench=wrench, current=cur)
        for name in ("nu_dot", "qdd", "coupling_wrench"):
            assert_close(getattr(dense, name), getattr(out0, name), 1e-10, f"{case} dense {name}")


def test_long_chain_aba_agrees_with_dense_solve():
    desc = URVM.serial_chain(24)
    model = ArticulatedBodyModel(desc)
    rng = np.random.default_rng(13)
    s = random_state(rng, 24, 4)
    tau, volt, wrench, cur = random_inputs(rng, 24, 4)
    out = model.forward_dynamics(s, tau=tau, voltage=volt, wrench=wrench, current=cur)
    dense = dense_forward_dynamics(
        model.model, model.data, s, tau=tau, voltage=volt, wrench=wrench, current=cur
    )
    assert_close(out.qdd, dense.qdd, 1e-9, "chain24 qdd")
    assert_close(out.nu_dot, dense.nu_dot, 1e-9, "chain24 nu_dot")


def test_vehicle_without_arm_matches_its_mjcf():
    desc = URVM.serial_chain(0)
    plant = make_plant(desc.to_mjcf())
    model = ArticulatedBodyModel(desc)
    rng = np.random.default_rng(14)
    for k in range(20):
        s = random_state(rng, 0, 4)
        tau, volt, wrench, cur = random_inputs(rng, 0, 4)
        out, ref = model_and_plant(model, plant, s, tau, volt, wrench, cur)
        assert_close(out.nu_dot, ref.nu_dot, REL, f"vehicle-only state {k} nu_dot")
        assert_close(out.ua_dot, ref.ua_dot, REL, f"vehicle-only state {k} ua_dot")
        assert np.all(out.coupling_wrench == 0.0)
