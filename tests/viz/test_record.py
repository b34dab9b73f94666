"""record(): the written .rrd read back against the run's saved arrays."""
import numpy as np
import pytest

from urvm_mj import viz
from urvm_mj.experiments.output import ExperimentOutput
from urvm_mj.state import euler_to_rotation, quat_to_rotation
from urvm_mj.viz import paths
from urvm_mj.viz import scene as scn
from urvm_mj.viz import time_series as ser


def _quat_xyzw_to_R(q):
    x, y, z, w = q
    return quat_to_rotation(np.array([w, x, y, z]) / np.linalg.norm(q))


@pytest.fixture(scope="module")
def mobile_rrd(tmp_path_factory, mobile):
    """mobile-base written the way the runner writes it: .npz per case, then the recording."""
    out = tmp_path_factory.mktemp("mb")
    with ExperimentOutput(out, "mobile-base") as o:
        for case, arrays in mobile.cases.items():
            o.save_case(case, arrays)
        viz.record(mobile, o.path / "recording.rrd")
    return out / "mobile-base"


def test_entities_and_timeline(mobile_rrd, read):
    rec = read(mobile_rrd / "recording.rrd")
    e = rec.entities
    for body in ("vehicle", "link1", "link2", "link3"):
        assert f"/world/released/{body}" in e
    assert "/world/released/vehicle/hull" in e
    assert "/world/released/thrusters" in e
    assert "/world/released/ee_path/0" in e and "/world/released/vehicle_trail/0" in e
    assert "/world/ideal/ideal_ee_path" in e
    assert "/world/ideal/vehicle" not in e          # the ideal case is drawn as its path only
    for case in ("ideal", "released"):
        for name, lab in (("q", "q1"), ("qd", "q3"), ("eta", "psi"), ("nu", "r"), ("coupling_wrench", "N"),
                          ("ee", "x")):
            assert f"/series/{case}/{name}/{lab}" in e
    assert not any(p.startswith("/series/released/qpos") for p in e)
    assert rec.timelines() == {"sim_time"}
    # the world frame: x Forward (5), y Right (3), z Down (2), Rerun's ViewDir codes
    assert rec.static("/world", "ViewCoordinates:xyz") == [[5, 3, 2]]


def test_series_equal_saved_arrays_at_logged_times(mobile_rrd, read):
    rec = read(mobile_rrd / "recording.rrd")
    checked = 0
    for case in ("ideal", "released"):
        saved = np.load(mobile_rrd / f"{case}.npz")
        t = saved["t"]
        for name in ("q", "qd", "eta", "nu", "coupling_wrench", "ee", "tau"):
            a = saved[name]
            for j, lab in enumerate(ser.labels(name, a.shape[1], {"joints": ["q1", "q2", "q3"]})):
                ts, vals = rec.column(f"/series/{case}/{name}/{lab}", "Scalars:scalars")
                np.testing.assert_array_equal(np.round(ts * 1e9), np.round(t * 1e9))
                np.testing.assert_array_equal(np.array(vals)[:, 0], a[:, j])   # float64, exact
                checked += 1
    assert checked == 2 * (3 + 3 + 6 + 6 + 6 + 3 + 3)


def test_body_transforms_match_the_plant(mobile_rrd, read):
    """Vehicle pose against eta (the plant's own state, not the replay), and the end-effector
    site through the logged link-3 transform against the plant's ee: catches wxyz/xyzw mix-ups."""
    rec = read(mobile_rrd / "recording.rrd")
    c = np.load(mobile_rrd / "released.npz")
    ts, tr = rec.column("/world/released/vehicle", "Transform3D:translation")
    _, qs = rec.column("/world/released/vehicle", "Transform3D:quaternion")
    np.testing.assert_array_equal(np.round(ts * 1e9), np.round(c["t"] * 1e9))
    np.testing.assert_allclose(np.array(tr)[:, 0], c["eta"][:, :3], atol=1e-6)      # float32 in Rerun
    for k in (0, len(ts) // 2, len(ts) - 1):
        np.testing.assert_allclose(_quat_xyzw_to_R(qs[k][0]), euler_to_rotation(c["eta"][k, 3:]), atol=1e-6)
    _, tr3 = rec.column("/world/released/link3", "Transform3D:translation")
    _, q3 = rec.column("/world/released/link3", "Transform3D:quaternion")
    ee_site = np.array([0.298, 0.0, 0.0])
    for k in range(0, len(ts), 5):
        ee = np.array(tr3[k][0]) + _quat_xyzw_to_R(q3[k][0]) @ ee_site
        np.testing.assert_allclose(ee, c["ee"][k], atol=2e-6)
    assert np.linalg.norm(c["ee"][-1] - c["ee"][0]) > 0.02   # the arm moved: the check is not vacuous
    assert abs(c["eta"][-1, 5]) > 1e-3                        # and the vehicle yawed


def test_growing_paths_rebuild_the_saved_path(mobile_rrd, read):
    rec = read(mobile_rrd / "recording.rrd")
    for case in ("ideal", "released"):
        ee = np.load(mobile_rrd / f"{case}.npz")["ee"]
        chunks = {}
        for p in rec.entities:
            if p.startswith(f"/world/{case}/ee_path/"):
                _, strips = rec.column(p, "LineStrips3D:strips")
                assert all(len(s[0]) <= paths.CHUNK + 1 for s in strips)   # bounded per sample
                chunks[int(p.rsplit("/", 1)[1])] = [s[0] for s in strips]
        np.testing.assert_allclose(paths.assemble(chunks), ee, atol=1e-6)
    ideal = np.load(mobile_rrd / "ideal.npz")["ee"]
    full = rec.static("/world/ideal/ideal_ee_path", "LineStrips3D:strips")
    np.testing.assert_allclose(np.array(full[0]), ideal, atol=1e-6)


def test_thrust_arrows_current_and_control_series(tmp_path, thrusting, read):
    result, plant = thrusting
    viz.record(result, tmp_path / "r.rrd")
    rec = read(tmp_path / "r.rrd")
    c = result.case("controlled")
    ts, vec = rec.column("/world/controlled/thrusters", "Arrows3D:vectors")
    _, org = rec.column("/world/controlled/thrusters", "Arrows3D:origins")
    np.testing.assert_array_equal(np.round(ts * 1e9), np.round(c["t"] * 1e9))
    plant.reset()
    Lam = plant.thruster_map()       # body-frame thrust directions, from the plant
    for k in (1, len(ts) - 1):
        R = euler_to_rotation(c["eta"][k, 3:])
        expect = (R @ Lam[:3]).T * scn.THRUST_SCALE * c["thrust"][k][:, None]
        np.testing.assert_allclose(np.array(vec[k]), expect, atol=1e-6)
        assert np.all(np.abs(c["thrust"][k]) > 1e-3)
        # origins: the sites, which are on the hull (within its half-diagonal of the CoM)
        d = np.linalg.norm(np.array(org[k]) - c["eta"][k, :3], axis=1)
        assert np.all(d < np.linalg.norm([0.298, 0.222, 0.077]))
    _, cur = rec.column("/world/controlled/current", "Arrows3D:vectors")
    np.testing.assert_allclose(np.array(cur)[:, 0], np.tile(scn.CURRENT_SCALE * np.array([0.1, -0.2, 0.05]),
                                                            (len(ts), 1)), atol=1e-7)
    for j, dof in enumerate(["x", "y", "psi"]):
        _, s = rec.column(f"/series/controlled/s/{dof}", "Scalars:scalars")
        np.testing.assert_array_equal(np.array(s)[:, 0], c["s"][:, j])
        _, lo = rec.column(f"/series/controlled/minus_boundary_layer/{dof}", "Scalars:scalars")
        np.testing.assert_array_equal(np.array(lo)[:, 0], -c["boundary_layer"][:, j])
    _, wz = rec.column("/series/controlled/wrench_cmd/Z", "Scalars:scalars")
    np.testing.assert_array_equal(np.array(wz)[:, 0], c["wrench_cmd"][:, 2])
    _, om = rec.column("/series/controlled/omega/sway_aft", "Scalars:scalars")
    np.testing.assert_array_equal(np.array(om)[:, 0], c["omega"][:, 3])


def test_sweep_case_goes_on_its_own_axis(tmp_path, read):
    from urvm_mj.experiments import ExperimentResult
    sweep = {"t": np.zeros(4), "advance_speed": np.array([0.0, 0.5, 1.0, 1.5]),
             "thrust": np.array([4., 3, 2, 1])}
    step = {"t": np.array([0.0, 0.1, 0.2]), "thrust": np.array([0.0, 5.0, 4.0])}
    viz.record(ExperimentResult("thruster-step", {"step": step, "advance": sweep}, {}), tmp_path / "r.rrd")
    rec = read(tmp_path / "r.rrd")
    ts, v = rec.column("/series/advance/thrust", "Scalars:scalars", timeline="advance_speed_x1000")
    assert list(ts) == [0, 500, 1000, 1500] and [x[0] for x in v] == [4, 3, 2, 1]
    ts, v = rec.column("/series/step/thrust", "Scalars:scalars")
    np.testing.assert_allclose(ts, step["t"]) and [x[0] for x in v] == [0, 5, 4]
    assert not any(p.startswith("/world/step/") for p in rec.entities)     # no model: no scene


def test_blueprint_is_written_and_grouped_like_the_thesis(mobile_rrd, mobile):
    import rerun as rr
    reader = rr.chunk.RrdReader(str(mobile_rrd / "recording.rrd"))
    assert len(reader.blueprints()) == 1
    from urvm_mj.viz.recording import case_loggers
    _, logged, names = case_loggers(mobile)
    panels = dict(viz.blueprints.panels("mobile-base", list(mobile.cases), logged, ideal="ideal",
                                        names=names))
    assert panels["Fig 5.7a joint 1 q1 (rad)"] == ["series/ideal/q/q1", "series/released/q/q1"]
    assert panels["Fig 5.5 coupling moment N (N m)"] == ["series/released/coupling_wrench/N"]
    # an experiment without a layout: one panel per series name, nothing dropped
    generic = viz.blueprints.panels("my-experiment", list(mobile.cases), logged)
    assert sorted(p for _, ps in generic for p in ps) == sorted(logged)
    # a control layout keeps only what exists
    assert viz.blueprints.panels("station-keeping", list(mobile.cases), logged)[0][0].startswith("Fig 6.16")


def test_control_layouts_follow_the_controlled_dofs(thrusting):
    from urvm_mj.viz.recording import case_loggers
    result, _ = thrusting
    _, logged, names = case_loggers(result)
    p = dict(viz.blueprints.panels("station-keeping", ["controlled"], logged, names=names, info=result.info))
    assert p["Fig 6.14 s and boundary layers +-Phi: psi"] == [
        "series/controlled/s/psi", "series/controlled/boundary_layer/psi",
        "series/controlled/minus_boundary_layer/psi"]
    assert p["Fig 6.15 commanded vs delivered wrench"] == [
        "series/controlled/wrench_cmd/X", "series/controlled/wrench_cmd/Y", "series/controlled/wrench_cmd/N"]
    assert "Fig 6.13 vehicle pose error, body frame" not in p     # no error_body here: no empty panel
    p = dict(viz.blueprints.panels("thruster-control", ["controlled"], logged, names=names,
                                   info={"thruster": 2}))
    assert p["Fig 6.8 propeller rate Omega (rad/s)"] == ["series/controlled/omega/sway_fwd"]


def test_record_is_deterministic_in_content(tmp_path, fixed, read):
    viz.record(fixed, tmp_path / "a.rrd")
    viz.record(fixed, tmp_path / "b.rrd")
    a, b = read(tmp_path / "a.rrd"), read(tmp_path / "b.rrd")
    assert a.entities == b.entities
    for p in ("/world/fixed/link2", "/series/fixed/q/q1"):
        comp = "Transform3D:translation" if p.startswith("/world") else "Scalars:scalars"
        assert a.column(p, comp) [1] == b.column(p, comp)[1]
    # fixed-base: the only case is the ideal one, and it is drawn (arm replayed)
    assert "/world/fixed/link3/link3" in a.entities


@pytest.mark.parametrize("which", ["mobile", "thrusting"])
def test_lines_in_a_panel_have_distinct_colours(tmp_path, which, request, read):
    from urvm_mj.viz.recording import case_loggers
    result = request.getfixturevalue(which)
    result = result[0] if isinstance(result, tuple) else result
    viz.record(result, tmp_path / "r.rrd")
    rec = read(tmp_path / "r.rrd")
    _, logged, names = case_loggers(result)
    panels = viz.blueprints.panels(result.name, list(result.cases), logged, ideal=result.ideal_case,
                                   names=names,
                                   info=result.info)
    assert panels
    for title, entity_paths in panels:
        colours = [rec.static("/" + p, "SeriesLines:colors")[0] for p in entity_paths
                   if not p.split("/")[2] == "minus_boundary_layer"]   # -Phi shares Phi's colour on purpose
        assert len(set(colours)) == len(colours), title
