"""fixed-base (thesis 5.3.2, Fig 5.2-5.3) and mobile-base (5.3.3, Fig 5.4-5.8): the pilot's
torques on a welded vehicle (the ideal path) and on a released one (no thrusters)."""
import numpy as np

from ..plant import Plant
from ..records import ExperimentResult, unwrapped
from ..scenarios import THESIS_TORQUES
from .run_loop import simulate as run


def _ideal(mjcf, tau, duration, integrator, timestep, record_every, progress):
    plant = Plant(mjcf, fixed_base=True, thrusters=False, integrator=integrator, timestep=timestep)
    return plant, run(plant, duration, tau=tau, record_every=record_every, progress=progress, label="fixed")


def fixed_base(*, mjcf=None, tau=THESIS_TORQUES, duration=10.0, integrator="rk4", timestep=0.001,
               record_every=10, progress=True):
    plant, c = _ideal(mjcf, tau, duration, integrator, timestep, record_every, progress)
    j1 = plant.data.xpos[plant.model.jnt_bodyid[plant.hydro.arm_joint_ids[0]]]
    radius = np.linalg.norm(c["ee"][:, :2] - j1[:2], axis=1)
    metrics = {
        "max_abs_q2_rad": float(np.max(np.abs(c["q"][:, 1]))),
        "max_abs_q3_rad": float(np.max(np.abs(c["q"][:, 2]))),
        "ee_radius_about_joint1_m": [float(radius.min()), float(radius.max())],
        "ee_max_abs_z_m": float(np.max(np.abs(c["ee"][:, 2]))),
        "q1_final_rad": float(c["q"][-1, 0]),
        "qd1_final_rad_s": float(c["qd"][-1, 0]),
    }
    return ExperimentResult("fixed-base", {"fixed": c}, metrics, model=plant.model, ideal_case="fixed")


def mobile_base(*, mjcf=None, tau=THESIS_TORQUES, duration=10.0, integrator="rk4", timestep=0.001,
                record_every=10, progress=True):
    _, ideal = _ideal(mjcf, tau, duration, integrator, timestep, record_every, progress)
    plant = Plant(mjcf, thrusters=False, integrator=integrator, timestep=timestep)
    rel = run(plant, duration, tau=tau, record_every=record_every, progress=progress, label="released")
    dev = np.linalg.norm(rel["ee"] - ideal["ee"], axis=1)
    eta = unwrapped("eta", rel["eta"])   # angles through +/-pi: report the angle turned
    metrics = {
        "max_abs_x_m": float(np.max(np.abs(eta[:, 0]))),
        "max_abs_y_m": float(np.max(np.abs(eta[:, 1]))),
        "max_abs_psi_rad": float(np.max(np.abs(eta[:, 5]))),
        "max_abs_z_m": float(np.max(np.abs(eta[:, 2]))),
        "max_abs_phi_rad": float(np.max(np.abs(eta[:, 3]))),
        "max_abs_theta_rad": float(np.max(np.abs(eta[:, 4]))),
        "ee_deviation_from_ideal_rms_m": float(np.sqrt(np.mean(dev ** 2))),
        "ee_deviation_from_ideal_max_m": float(dev.max()),
        "max_abs_coupling_X_N": float(np.max(np.abs(rel["coupling_wrench"][:, 0]))),
        "max_abs_coupling_Y_N": float(np.max(np.abs(rel["coupling_wrench"][:, 1]))),
        "max_abs_coupling_N_Nm": float(np.max(np.abs(rel["coupling_wrench"][:, 5]))),
    }
    return ExperimentResult("mobile-base", {"ideal": ideal, "released": rel}, metrics, model=plant.model,
                            ideal_case="ideal")


def _ee_path(ax, result, names):
    for n in names:
        c = result.case(n)
        ax.plot(c["ee"][:, 0], c["ee"][:, 1], label=n)
    ax.set_xlabel("X (m)"); ax.set_ylabel("Y (m)"); ax.axis("equal"); ax.legend()
    ax.invert_yaxis()  # z down, y starboard: looking down on the X-Y plane


def figures_fixed(result, folder, plt):
    c = result.case("fixed")
    fig, ax = plt.subplots(figsize=(5, 5)); _ee_path(ax, result, ["fixed"])
    ax.set_title("Fig 5.2 end-effector path")
    fig.tight_layout(); fig.savefig(folder / "fig5_2_ee_path.png", dpi=110); plt.close(fig)
    fig, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    ax[0].plot(c["t"], c["q"]); ax[0].set_ylabel("q (rad)"); ax[0].legend(["q1", "q2", "q3"])
    ax[1].plot(c["t"], c["qd"]); ax[1].set_ylabel("qd (rad/s)"); ax[1].set_xlabel("t (s)")
    ax[0].set_title("Fig 5.3 joint states, fixed base")
    fig.tight_layout(); fig.savefig(folder / "fig5_3_joints.png", dpi=110); plt.close(fig)


def figures_mobile(result, folder, plt):
    c = result.case("released")
    t = c["t"]
    fig, ax = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    for a, k, lab in zip(ax, (0, 1, 5), ("X (N)", "Y (N)", "N (N m)")):
        a.plot(t, c["coupling_wrench"][:, k]); a.set_ylabel(lab)
    ax[0].set_title("Fig 5.4-5.5 coupling wrench on the vehicle (body frame)"); ax[2].set_xlabel("t (s)")
    fig.tight_layout(); fig.savefig(folder / "fig5_4-5_5_coupling.png", dpi=110); plt.close(fig)
    fig, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    eta = unwrapped("eta", c["eta"])
    ax[0].plot(t, eta[:, [0, 1, 5]]); ax[0].legend(["x (m)", "y (m)", "psi (rad, unwrapped)"])
    ax[1].plot(t, c["nu"][:, [0, 1, 5]]); ax[1].legend(["u (m/s)", "v (m/s)", "r (rad/s)"])
    ax[1].set_xlabel("t (s)")
    ax[0].set_title("Fig 5.6 released vehicle")
    fig.tight_layout(); fig.savefig(folder / "fig5_6_vehicle.png", dpi=110); plt.close(fig)
    fig, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for n in ("ideal", "released"):
        ax[0].plot(result.case(n)["t"], result.case(n)["q"][:, 0], label=n)
        ax[1].plot(result.case(n)["t"], result.case(n)["qd"][:, 0], label=n)
    ax[0].set_ylabel("q1 (rad)"); ax[1].set_ylabel("qd1 (rad/s)"); ax[0].legend(); ax[1].set_xlabel("t (s)")
    ax[0].set_title("Fig 5.7 joint 1")
    fig.tight_layout(); fig.savefig(folder / "fig5_7_joint1.png", dpi=110); plt.close(fig)
    fig, ax = plt.subplots(figsize=(5, 5)); _ee_path(ax, result, ["ideal", "released"])
    ax.set_title("Fig 5.8 end-effector path, vehicle floating")
    fig.tight_layout(); fig.savefig(folder / "fig5_8_ee_path.png", dpi=110); plt.close(fig)
