"""The scene comes from any MJCF: every geom type, a model without urvm annotations."""
import mujoco
import numpy as np
import rerun as rr

from urvm_mj.viz import Scene, paths
from urvm_mj.viz import scene as scn

XML = """
<mujoco>
  <asset><mesh name="tet" vertex="0 0 0  1 0 0  0 1 0  0 0 1"/></asset>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.1"/>
    <body name="rov" pos="0 0 1">
      <freejoint/>
      <geom name="b" type="box" size="0.3 0.2 0.1" rgba="0.95 0.75 0.1 1"/>
      <geom name="c" type="cylinder" size="0.05 0.2" pos="0.1 0 0"/>
      <geom name="k" type="capsule" size="0.02 0.1"/>
      <geom name="s" type="sphere" size="0.07"/>
      <geom name="e" type="ellipsoid" size="0.1 0.2 0.3"/>
      <geom name="m" type="mesh" mesh="tet"/>
      <geom name="hidden" type="sphere" size="1" group="3"/>
      <site name="prop" pos="-0.3 0 0" quat="0 0 0 1"/>
      <body name="arm" pos="0.3 0 0">
        <joint name="j" axis="0 0 1"/><geom type="box" size="0.1 0.01 0.01"/>
      </body>
    </body>
  </worldbody>
  <actuator><general name="prop" site="prop" gear="1 0 0 0 0 0"/></actuator>
</mujoco>
"""


def test_every_geom_type_and_no_annotations(tmp_path):
    m = mujoco.MjModel.from_xml_string(XML)
    sc = Scene(m)
    kinds = {name: type(scn.geom_archetype(m, g)).__name__
             for geoms in sc.geoms.values() for name, g in geoms}
    assert kinds == {"floor": "Boxes3D", "b": "Boxes3D", "c": "Cylinders3D", "k": "Capsules3D",
                     "s": "Ellipsoids3D", "e": "Ellipsoids3D", "m": "Mesh3D",
                     "geom8": "Boxes3D"}   # unnamed: by id
    assert sc.thruster_names == ["prop"] and sc.vehicle_body == m.body("rov").id
    assert sc.joint_names == ["j"]
    qpos = np.tile(m.qpos0, (2, 1))
    qpos[1, 7] = np.pi / 2                               # the arm joint turns a quarter
    poses = sc.replay(qpos)
    np.testing.assert_allclose(poses.body_pos[0, m.body("rov").id], [0, 0, 1])
    np.testing.assert_allclose(poses.body_quat[1, m.body("arm").id], [0, 0, np.sqrt(0.5), np.sqrt(0.5)],
                               atol=1e-12)
    np.testing.assert_allclose(poses.thruster_axis[0, 0], [-1, 0, 0],
                               atol=1e-12)   # site turned 180 deg about z
    np.testing.assert_allclose(poses.thruster_pos[0, 0], [-0.3, 0, 1], atol=1e-12)
    # sizes: MuJoCo half-length vs Rerun full length; capsule shifted to be centred
    arch = scn.geom_archetype(m, m.geom("k").id)
    batches = {b.component_descriptor().component: b for b in arch.as_component_batches()}
    assert np.isclose(batches["Capsules3D:lengths"].as_arrow_array().to_pylist()[0], 0.2)
    assert np.allclose(batches["Capsules3D:translations"].as_arrow_array().to_pylist()[0], [0, 0, -0.1])
    rec = rr.RecordingStream("test")
    rec.save(tmp_path / "s.rrd")
    sc.log_static(rec, "world/x")
    rec.disconnect()
    store = rr.chunk.RrdReader(str(tmp_path / "s.rrd")).stream().collect()
    ents = {c.entity_path for c in store.stream().to_chunks()}
    assert "/world/x/rov/b" in ents and "/world/x/world/floor" in ents and "/world/x/rov/hidden" not in ents


def test_fixed_base_qpos_replays_on_the_floating_model():
    from urvm_mj import Plant
    floating = Plant(thrusters=False)
    sc = Scene(floating.model)
    arm = np.array([[0.3, -0.2, 0.1]])
    q = sc.qpos_for(arm)
    np.testing.assert_array_equal(q[0, :7], floating.model.qpos0[:7])
    np.testing.assert_array_equal(q[0, 7:], arm[0])
    assert sc.qpos_for(np.zeros((1, 5))) is None


def test_growing_path_chunks_join_and_stay_bounded(tmp_path):
    rec = rr.RecordingStream("test")
    rec.save(tmp_path / "p.rrd")
    P = np.cumsum(np.random.default_rng(0).normal(size=(100, 3)), axis=0)
    gp = paths.GrowingPath("p", [255, 0, 0], chunk=8)
    for i0 in range(0, 100, 7):                         # slices that do not align with chunks
        gp.log(rec, "sim_time", np.arange(i0, min(i0 + 7, 100)) * 0.01, P[i0:i0 + 7])
    rec.disconnect()
    store = rr.chunk.RrdReader(str(tmp_path / "p.rrd")).stream().collect()
    chunks = {}
    for c in store.stream().to_chunks():
        if not c.is_static and c.entity_path.startswith("/p/"):
            strips = c.to_record_batch().column("LineStrips3D:strips").to_pylist()
            chunks.setdefault(int(c.entity_path.rsplit("/", 1)[1]), []).extend(s[0] for s in strips)
    assert sorted(chunks) == list(range(13))
    assert max(len(s) for v in chunks.values() for s in v) == 9      # chunk + the joining point
    np.testing.assert_allclose(paths.assemble(chunks), P, atol=1e-4)
