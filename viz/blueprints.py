"""Default blueprints: the 3D view beside the plots, grouped like the thesis' figures.

A layout is a list of panels ``(title, [(series name, labels), ...], cases)``:
- labels: ``ALL``, a list of component labels, or a token resolved from the run:
  ``"@dofs"`` (the controlled DOFs, result.info["dofs"]), ``"@dof_wrench"`` / ``"@dof_twist"``
  (the wrench / velocity components of those DOFs: x -> X / u, psi -> N / r, ...),
  ``"@thruster"`` (the thruster named by result.info["thruster"]).
- a title containing ``{dof}`` becomes one panel per controlled DOF, its tokens narrowed to it.
- cases: ``"all"``, ``"non_ideal"`` (leave out the ideal case, e.g. its zero pose error),
  ``"with:NAME"`` (the cases that have series NAME, e.g. the controlled ones) or a tuple of names.
Every panel collects its series from the cases that have them, and panels with nothing logged
are dropped, so a layout never shows empty views and a user's variant of an experiment still gets
the panels it can fill. Experiments without a layout get one panel per series name.
"""
import rerun.blueprint as rrb

from . import time_series as ser

ALL = None
# Above (world -z), ahead and to port of the vehicle, looking at the arm's workspace.
EYE = rrb.EyeControls3D(position=[1.4, -1.5, -1.4], look_target=[0.3, 0.3, 0.0], eye_up=[0.0, 0.0, -1.0])
VIEW_3D = "URVM (world frame, z down)"

_POSE_INDEX = {d: i for i, d in enumerate(ser.POSE)}

LAYOUTS = {
    "thruster-step": [
        ("Fig 4.5 propeller rate Omega (rad/s)", [("omega", ALL)], ("step",)),
        ("Fig 4.6 thrust (N)", [("thrust", ALL)], ("step",)),
        ("Fig 4.7 axial inflow u_a (m/s)", [("ua", ALL)], ("step",)),
        ("voltage (V)", [("voltage", ALL)], ("step",)),
        ("Fig 4.8 steady thrust and u_a vs advance speed (timeline advance_speed_x1000)",
         [("thrust", ALL), ("ua", ALL)], ("advance",)),
    ],
    "fixed-base": [
        ("Fig 5.3a joint positions q (rad)", [("q", ALL)], "all"),
        ("Fig 5.3b joint velocities qd (rad/s)", [("qd", ALL)], "all"),
        ("pilot torques tau (N m)", [("tau", ALL)], "all"),
        ("end-effector position (m)", [("ee", ALL)], "all"),
    ],
    "mobile-base": [
        ("Fig 5.4 coupling force X, Y (N)", [("coupling_wrench", ["X", "Y"])], "non_ideal"),
        ("Fig 5.5 coupling moment N (N m)", [("coupling_wrench", ["N"])], "non_ideal"),
        ("Fig 5.6a vehicle x, y (m), psi (rad)", [("eta", ["x", "y", "psi"])], "non_ideal"),
        ("Fig 5.6b vehicle u, v (m/s), r (rad/s)", [("nu", ["u", "v", "r"])], "non_ideal"),
        ("Fig 5.7a joint 1 q1 (rad)", [("q", ["q1"])], "all"),
        ("Fig 5.7b joint 1 qd1 (rad/s)", [("qd", ["q1"])], "all"),
        ("z, phi, theta (stay zero)", [("eta", ["z", "phi", "theta"])], "non_ideal"),
    ],
    "thruster-control": [
        ("Fig 6.7 thrust vs commanded (N)", [("thrust", "@thruster"), ("thrust_cmd", "@thruster")], "all"),
        ("Fig 6.8 propeller rate Omega (rad/s)", [("omega", "@thruster")], "all"),
        ("Fig 6.9 u_a and its estimate (m/s)", [("ua", "@thruster"), ("ua_est", "@thruster")], "all"),
        ("voltage (V)", [("voltage", "@thruster")], "all"),
        ("other thrusters: thrust (N)", [("thrust", ALL)], "all"),
    ],
    "station-keeping": [
        ("Fig 6.13 vehicle pose error, body frame", [("error_body", "@dofs")], "non_ideal"),
        ("Fig 6.14 s and boundary layers +-Phi: {dof}",
         [("s", "@dofs"), ("boundary_layer", "@dofs"), ("minus_boundary_layer", "@dofs")], "all"),
        ("Fig 6.15 commanded vs delivered wrench",
         [("wrench_cmd", "@dof_wrench"), ("wrench_delivered", "@dof_wrench")],
         "all"),
        ("Fig 6.16a joint positions q (rad)", [("q", ALL)], "all"),
        ("Fig 6.16b joint velocities qd (rad/s)", [("qd", ALL)], "all"),
        ("Fig 6.17 vehicle velocities", [("nu", "@dof_twist")], "non_ideal"),
        ("Fig 6.18a axial inflow u_a and estimate (m/s)", [("ua", ALL), ("ua_est", ALL)], "with:ua_est"),
        ("Fig 6.18b propeller rate Omega (rad/s)", [("omega", ALL)], "with:thrust_cmd"),
        ("Fig 6.19-6.24 coupling vs thrusters and their sum: {dof}",
         [("coupling_wrench", "@dof_wrench"), ("wrench_delivered", "@dof_wrench"),
          ("residual_wrench", "@dof_wrench")],
         "non_ideal"),
    ],
    "comparative": [
        ("Fig 6.25 end-effector absolute error (m)", [("ee_error", ALL)], "non_ideal"),
        ("Fig 6.26 vehicle pose error, body frame: {dof}", [("error_body", "@dofs")], "non_ideal"),
        ("s and boundary layers +-Phi: {dof}",
         [("s", "@dofs"), ("boundary_layer", "@dofs"), ("minus_boundary_layer", "@dofs")], "all"),
        ("commanded vs delivered wrench",
         [("wrench_cmd", "@dof_wrench"), ("wrench_delivered", "@dof_wrench")],
         "all"),
        ("joint 1 q1 (rad)", [("q", ["q1"])], "all"),
    ],
}


def _resolve(labs, dofs, names, info):
    """Component labels for a panel entry (None: all components)."""
    if not isinstance(labs, str):
        return labs
    if labs == "@thruster":
        k, th = (info or {}).get("thruster"), names.get("thrusters") or []
        return [th[k]] if isinstance(k, int) and 0 <= k < len(th) else ALL
    if labs == "@dofs":
        return list(dofs) if dofs else ALL
    if labs in ("@dof_wrench", "@dof_twist"):
        table = ser.WRENCH if labs == "@dof_wrench" else ser.TWIST
        return [table[_POSE_INDEX[d]] for d in dofs if d in _POSE_INDEX] if dofs else ALL
    raise ValueError(f"unknown label token {labs!r}")


def _match(logged, case, name, labs):
    if labs is ALL:
        base = ser.entity(case, name)
        return [p for p in logged if p == base or p.startswith(base + "/")]
    want = [ser.entity(case, name, lab) for lab in labs]
    want += [ser.entity(case, name)] if len(labs) == 1 else []
    return [p for p in logged if p in want]


def panels(experiment, cases, logged, *, ideal=None, names=None, info=None):
    """[(title, [entity paths])] for ``experiment`` given the series entities actually logged."""
    names = names or {}
    info = info or {}
    dofs = [str(d) for d in info.get("dofs") or []]
    layout = LAYOUTS.get(experiment)
    if layout is None:
        seen = []
        for p in logged:                       # series/<case>/<name>[/<label>]
            n = p.split("/")[2]
            if n not in seen:
                seen.append(n)
        layout = [(n, [(n, ALL)], "all") for n in seen]
    out = []
    for title, wanted, which in layout:
        if which == "all":
            use = list(cases)
        elif which == "non_ideal":
            use = [c for c in cases if not (c == ideal and len(cases) > 1)]
        elif isinstance(which, str) and which.startswith("with:"):
            have = which[len("with:"):]
            use = [c for c in cases if _match(logged, c, have, ALL)]
        else:
            use = [c for c in cases if c in which]
        groups = [(title.format(dof=d), [d]) for d in dofs] if "{dof}" in title and dofs else \
            [(title.replace(": {dof}", "").replace("{dof}", ""), dofs)]
        for t, ds in groups:
            contents = [p for name, labs in wanted for c in use
                        for p in _match(logged, c, name, _resolve(labs, ds, names, info))]
            if contents:
                out.append((t, contents))
    return out


def plot(title, contents):
    """A time-series view; the legend top right, where runs are usually quiet (transients come first)."""
    return rrb.TimeSeriesView(name=title, origin="/", contents=contents,
                              plot_legend=rrb.PlotLegend(corner=rrb.components.Corner2D.RightTop))


def blueprint(experiment, cases, logged, *, has_scene=True, ideal=None, names=None, info=None):
    """The default blueprint: 3D view (if there is a scene) left, the thesis' plot groups in a grid."""
    views = [plot(title, contents)
             for title, contents in panels(experiment, cases, logged, ideal=ideal, names=names, info=info)]
    plots = rrb.Grid(*views, grid_columns=2 if len(views) > 3 else 1) if views else None
    parts = []
    if has_scene:
        parts.append(rrb.Spatial3DView(name=VIEW_3D, origin="world", eye_controls=EYE))
    if plots is not None:
        parts.append(plots)
    if not parts:
        return rrb.Blueprint(auto_views=True)
    root = rrb.Horizontal(*parts, column_shares=[2, 3]) if len(parts) == 2 else parts[0]
    return rrb.Blueprint(root, rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
                         rrb.TimePanel(state="expanded"))
