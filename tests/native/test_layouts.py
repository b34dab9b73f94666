"""The layout tables of the C records (urvm_mj/native/src/urvm_layout.h) and the Python views built from
them (urvm_mj.native.layouts): every table covers its record (a struct up to its sizeof with nothing
but alignment padding between fields, a row of doubles without gaps or overlaps), the ctypes structures
have the C sizes, and a private build with same-size fields of UrvmLoop and of the model record
swapped (-DURVM_LAYOUT_SWAP_TEST) gives bit-identical closed-loop, controller and observation results:
Python reads the order from C, it does not restate it."""
import ctypes
import json
import os
import pathlib
import shutil
import subprocess
import sys
import textwrap

import mujoco
import pytest
from native_build import require_native

from urvm_mj import native
from urvm_mj.control import StationKeeper
from urvm_mj.model import URVM
from urvm_mj.native import layouts

SRC = pathlib.Path(__file__).resolve().parents[2] / "urvm_mj" / "native" / "src"
EXPECTED = {"model_header", "model_body", "ctl_header", "ctl_gain", "ctl_thruster", "ctl_state", "ctl_diag",
            "cen_header", "cen_output", "loop", "station_obs", "obs_row"}
DIMS = ((0, 0, 0), (1, 1, 1), (3, 4, 2), (7, 8, 6))


@pytest.fixture(autouse=True)
def _native():
    require_native()


def test_every_record_python_reads_has_a_table():
    assert EXPECTED <= set(layouts.records())


@pytest.mark.parametrize("record", sorted(EXPECTED))
def test_a_table_covers_its_record_without_gaps_or_overlaps(record):
    if layouts.unit(record) == layouts.BYTES:
        at = 0
        for f in layouts.fields(record):
            align = ctypes.alignment(layouts.CTYPES[f.type])
            assert f.count > 0 and f.count % ctypes.sizeof(layouts.CTYPES[f.type]) == 0, f
            assert at <= f.offset < at + align and f.offset % align == 0, (f, at)   # padding only
            at = f.offset + f.count
        size = layouts.size(record)
        assert at <= size < at + 8, (record, at, size)                               # tail padding only
        return
    for n, h, d in DIMS:
        at, size = 0, layouts.size(record, n, h, d)
        fs = layouts.fields(record, n, h, d)
        for k, f in enumerate(fs):
            assert f.offset == at, (record, n, h, d, f, at)
            if f.count < 0:                        # a tail to the end of the record: the last field
                assert k == len(fs) - 1 and f.offset == size, (record, f)
                at = size
            else:
                at += f.count
        assert at == size, (record, n, h, d, at, size)


def test_the_structures_have_the_c_sizes():
    lib = native.load()
    for record, size_fn in (("loop", "urvm_loop_struct_size"), ("station_obs", "urvm_env_obs_struct_size")):
        cls = layouts.structure(record)
        assert ctypes.sizeof(cls) == getattr(lib, size_fn)(), record
        for f in layouts.fields(record):
            assert getattr(cls, f.name).offset == f.offset, (record, f)


def test_the_controller_state_table_is_the_state_the_controller_reports():
    keeper = StationKeeper(URVM.thesis().estimated(scale=1.6, added_mass_coriolis=False, thrusters=False),
                           backend="native")
    c = keeper.compiled
    ndiag = c.lib.urvm_ctl_diag_size(c.handle)
    assert ndiag == layouts.size("ctl_diag", c.n, c.h, c.nd)
    assert layouts.size("ctl_state", h=c.h) + ndiag == c.lib.urvm_ctl_state_size(c.handle)


def test_an_unknown_record_is_refused_by_name():
    with pytest.raises(KeyError, match="no_such_record"):
        layouts.fields("no_such_record")
    with pytest.raises(ValueError, match="row of doubles"):
        layouts.structure("model_body")


# -- the reorder test -------------------------------------------------------------------------------
RUN = textwrap.dedent("""
    import hashlib, json, warnings
    import numpy as np
    warnings.simplefilter("ignore")
    from urvm_mj import Plant
    from urvm_mj.control import Measurement, StationKeeper
    from urvm_mj.control.centralized import CentralizedSMC, Reference
    from urvm_mj.env import observe
    from urvm_mj.experiments.ee_tracking import Q0
    from urvm_mj.loop import closed_loop
    from urvm_mj.model import URVM
    from urvm_mj.native import layouts
    from urvm_mj.scenarios import THESIS_TORQUES

    digest = hashlib.sha256()
    def feed(x):
        digest.update(np.ascontiguousarray(x, dtype=float).tobytes())
    desc = URVM.thesis().estimated(scale=1.6, added_mass_coriolis=False, thrusters=False)
    plant = Plant()
    keeper = StationKeeper(desc, backend="native")
    series = closed_loop(plant, 0.3, THESIS_TORQUES, keeper=keeper, backend="native", series="state")
    for key in sorted(series):
        feed(series[key])
    feed(plant.data.qpos); feed(plant.data.qvel); feed(plant.data.act); feed(keeper.compiled.state())
    other = Plant()
    other.set_state(q=np.asarray(Q0))
    ref = Reference.still([0.1, 0.0, 0.0, 0.0, 0.0, 0.1], np.asarray(Q0))
    cen = CentralizedSMC(desc, reference=lambda t, m: ref, thrust_limit=30.0, torque_limit=10.0,
                         backend="native")
    assert cen.backend == "native", cen.backend_note
    for _ in range(30):
        cmd = cen(Measurement.from_plant(other))
        feed(cmd.voltage); feed(cmd.tau)
        other.step(tau=cmd.tau, voltage=cmd.voltage)
    ob = observe.StationObserver(plant, (0.1, 0.2, 0.1, 0.2, 0.1))
    feed(ob.row(np.r_[np.zeros(6), 1.0, 0.0, 0.0, 0.0], np.ones(plant.n_joints)))
    at = {f"{r}.{f.name}": f.offset for r in ("loop", "model_body") for f in layouts.fields(r)}
    print(json.dumps({"digest": digest.hexdigest(), "offsets": at}))
""")


def _compile(out, defines):
    mj = pathlib.Path(mujoco.__file__).parent
    libmj = sorted(mj.glob("libmujoco.so*"))[0]
    cmd = ["gcc", "-std=c11", "-O1", "-fno-math-errno", "-pthread", "-fPIC", "-shared", f"-I{mj / 'include'}",
           f"-I{SRC}", *defines, "-o", str(out), *map(str, sorted(SRC.glob("*.c"))), str(libmj),
           f"-Wl,-rpath,{mj}", "-lm", "-pthread"]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


@pytest.mark.slow
def test_swapping_same_size_fields_in_c_changes_no_result(tmp_path):
    if shutil.which("gcc") is None:
        pytest.skip("no C compiler (gcc) to build the private libraries")
    libs = {"plain": tmp_path / "plain.so", "swapped": tmp_path / "swapped.so"}
    builds = {k: _compile(p, ["-DURVM_LAYOUT_SWAP_TEST"] if k == "swapped" else []) for k, p in libs.items()}
    for k, proc in builds.items():
        out, _ = proc.communicate(timeout=600)
        assert proc.returncode == 0, f"building the {k} library failed:\n{out}"
    got = {}
    for k, path in libs.items():
        env = dict(os.environ, URVM_MJ_NATIVE_LIBRARY=str(path))
        run = subprocess.run([sys.executable, "-c", RUN], env=env, capture_output=True, text=True,
                             timeout=600)
        assert run.returncode == 0, f"{k}: {run.stderr[-3000:]}"
        got[k] = json.loads(run.stdout.strip().splitlines()[-1])
    plain, swapped = got["plain"]["offsets"], got["swapped"]["offsets"]
    # the swap happened: m/d and k/n_total of UrvmLoop, KR0T/KKR0T and anchor/R0a of the model record
    for a, b in (("loop.m", "loop.d"), ("loop.k", "loop.n_total"), ("model_body.KR0T", "model_body.KKR0T"),
                 ("model_body.anchor", "model_body.R0a")):
        assert (swapped[a], swapped[b]) == (plain[b], plain[a]), (a, b)
    assert got["swapped"]["digest"] == got["plain"]["digest"]
