"""PlantLogger: a user's own loop, logged; the physics untouched by logging."""
import numpy as np
import pytest

from urvm_mj import Plant
from urvm_mj.records import record as sample
from urvm_mj.viz import PlantLogger

TAU = np.array([2.5, 0.0, 0.0])
VOLTS = np.array([5.0, -5.0, 3.0, 0.0])


def test_logged_run_is_the_bare_run_and_reads_back(tmp_path, read):
    steps, dec = 25, 10
    bare = Plant()
    expected = []
    for k in range(steps):
        bare.step(tau=TAU, voltage=VOLTS)
        if k % dec == 0:
            bare.forward(tau=TAU, voltage=VOLTS)
            expected.append(sample(bare))
    plant = Plant()
    with PlantLogger(plant, decimation=dec, path=tmp_path / "run.rrd", flush_every=2) as log:
        for _ in range(steps):
            log.step(tau=TAU, voltage=VOLTS)
    # logging (with its forward evaluations) leaves the trajectory bit-identical
    np.testing.assert_array_equal(plant.data.qpos, bare.data.qpos)
    np.testing.assert_array_equal(plant.data.act, bare.data.act)
    rec = read(tmp_path / "run.rrd")
    t = np.array([r["t"] for r in expected])
    assert len(t) == 3                                   # calls 0, 10, 20 of 25
    ts, q1 = rec.column("/series/run/q/q1", "Scalars:scalars")
    np.testing.assert_array_equal(np.round(ts * 1e9), np.round(t * 1e9))
    np.testing.assert_array_equal(np.array(q1)[:, 0], [r["q"][0] for r in expected])
    _, th = rec.column("/series/run/thrust/surge_stbd", "Scalars:scalars")
    np.testing.assert_array_equal(np.array(th)[:, 0], [r["thrust"][1] for r in expected])
    _, cw = rec.column("/series/run/coupling_wrench/N", "Scalars:scalars")
    np.testing.assert_array_equal(np.array(cw)[:, 0], [r["coupling_wrench"][5] for r in expected])
    assert "/world/run/vehicle/hull" in rec.entities and "/world/run/thrusters" in rec.entities


def test_extra_series_and_bad_decimation(tmp_path, read):
    plant = Plant(thrusters=False)
    with pytest.raises(ValueError, match="decimation must be a positive integer"):
        PlantLogger(plant, decimation=0, path=tmp_path / "x.rrd")
    log = PlantLogger(plant, decimation=1, path=tmp_path / "run.rrd", case="mine")
    for k in range(3):
        plant.step()
        log.log(s=[k, -k])
    log.close()
    log.close()                                          # idempotent
    with pytest.raises(RuntimeError, match="closed"):
        log.log()
    _, s1 = read(tmp_path / "run.rrd").column("/series/mine/s/1", "Scalars:scalars")
    assert [v[0] for v in s1] == [0.0, -1.0, -2.0]


def test_state_only_series_skip_the_dynamics(tmp_path, read):
    plant = Plant()
    with PlantLogger(plant, decimation=1, path=tmp_path / "run.rrd", series="state") as log:
        for _ in range(3):
            log.step(tau=TAU, voltage=VOLTS)
    rec = read(tmp_path / "run.rrd")
    assert "/series/run/eta/psi" in rec.entities and "/series/run/q/q1" in rec.entities
    assert not any(p.startswith(("/series/run/thrust", "/series/run/coupling_wrench")) for p in rec.entities)
    # the end-effector path still comes from the replayed qpos: it ends where the plant's site is
    _, strips = rec.column("/world/run/ee_path/0", "LineStrips3D:strips")
    assert len(strips) == 3
    plant.forward(tau=TAU, voltage=VOLTS)
    np.testing.assert_allclose(strips[-1][0][-1], plant.end_effector(), atol=1e-6)
    with pytest.raises(ValueError, match="series must be 'full' or 'state'"):
        PlantLogger(plant, series="some", path=tmp_path / "x.rrd")
