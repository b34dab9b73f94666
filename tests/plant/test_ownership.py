"""A Plant owns its MuJoCo resources: copies and pickles are new, independent Plants that step
bit-identically to the original, and nothing is freed twice, ever (checked in a fresh interpreter:
exit code 0 and nothing on stderr). Both backends (conftest)."""
import copy
import pickle
import subprocess
import sys
import textwrap

import mujoco
import numpy as np
import pytest

from urvm_mj import Plant, SimulationDiverged, State
from urvm_mj.hydro import Step

U = dict(tau=[1.0, 0.2, -0.3], voltage=[5.0, 5.0, 1.0, -1.0], wrench=[2.0, 0, 1.0, 0, 0.1, 0])


def run_clean(code, tmp_path, timeout=240):
    """Run ``code`` as a script in a fresh interpreter; it must exit 0 with an empty stderr."""
    script = tmp_path / "script.py"
    script.write_text(textwrap.dedent(code))
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=timeout,
                       cwd=tmp_path)
    assert r.returncode == 0, f"rc {r.returncode}\nstdout:\n{r.stdout}\nstderr:\n{r.stderr}"
    assert r.stderr == "", r.stderr
    return r.stdout


def full_state(p):
    s = np.empty(mujoco.mj_stateSize(p.model, mujoco.mjtState.mjSTATE_INTEGRATION))
    mujoco.mj_getState(p.model, p.data, s, mujoco.mjtState.mjSTATE_INTEGRATION)
    return s


def stepped(p, n=30):
    return p.step(**U, n=n).as_vector()


@pytest.mark.parametrize("how", ["pickle", "deepcopy", "copy"])
def test_copies_are_independent_and_step_bit_identically(how):
    p = Plant(current=Step((0.3, -0.1, 0.0), start=0.01, ramp=0.02))
    p.step(**U, n=7)
    q = {"pickle": lambda: pickle.loads(pickle.dumps(p)), "deepcopy": lambda: copy.deepcopy(p),
         "copy": lambda: copy.copy(p)}[how]()
    assert q.backend == p.backend
    assert q.model is not p.model and q.data is not p.data
    assert q.model._address != p.model._address and q.data._address != p.data._address
    np.testing.assert_array_equal(full_state(q), full_state(p))   # time, act, plugin state, inputs
    assert all(np.array_equal(a, b) for a, b in zip(q.inputs, p.inputs))
    np.testing.assert_array_equal(stepped(q), stepped(p))
    # independent: stepping one does not move the other
    before = p.state.as_vector()
    q.step(**U, n=5)
    np.testing.assert_array_equal(p.state.as_vector(), before)
    np.testing.assert_array_equal(stepped(q, 10), q.state.as_vector())


def test_copy_of_an_mjspec_plant_and_fixed_base(thesis):
    s = thesis()
    s.body("link2").mass = 1.3
    p = Plant(s, fixed_base=True, integrator="euler", timestep=0.002, drag=False)
    p.step(tau=[0.5, -0.2, 0.1], n=3)
    for q in (pickle.loads(pickle.dumps(p)), copy.deepcopy(p)):
        assert q.fixed_base and q.integrator == "euler" and q.timestep == 0.002
        assert q.model.body("link2").mass[0] == 1.3
        np.testing.assert_array_equal(q.step(tau=[0.5, -0.2, 0.1], n=20).as_vector(),
                                      copy.deepcopy(p).step(tau=[0.5, -0.2, 0.1], n=20).as_vector())


def test_a_copied_python_or_native_plant_keeps_hydrodynamics_and_thrusters():
    """The copy's thrusters spin up and its vehicle is buoyant, as the original's (not a dry fall)."""
    p = Plant()
    q = pickle.loads(pickle.dumps(p))
    r = copy.deepcopy(p)
    a = p.step(voltage=[10, 10, 0, 0], n=200)
    for c in (q, r):
        s = c.step(voltage=[10, 10, 0, 0], n=200)
        np.testing.assert_array_equal(s.omega, a.omega)
        np.testing.assert_array_equal(s.eta, a.eta)
    assert np.all(a.omega[:2] > 1.0)                      # the thrusters work
    dry = Plant(added_mass=False, drag=False, buoyancy=False, thrusters=False)
    assert abs(dry.step(n=200).eta[2] - a.eta[2]) > 1e-3    # and it is not the dry fall


def test_a_plant_with_an_unpicklable_current_refuses_clearly():
    p = Plant(current=lambda t: (np.zeros(3), np.zeros(3)))
    with pytest.raises(TypeError, match=r"cannot be pickled: its current .*lambda"):
        pickle.dumps(p)
    q = copy.deepcopy(p)   # a copy needs no pickling: the function is shared, the state is not
    np.testing.assert_array_equal(stepped(q), stepped(p))


def test_a_pickle_carries_its_model_not_a_file_name(tmp_path):
    """Unpickling rebuilds the model that was pickled, even if its MJCF file changed meanwhile."""
    from urvm_mj.plant.model_io import default_mjcf
    f = tmp_path / "urvm.xml"
    f.write_text(default_mjcf().read_text())
    p = Plant(str(f))
    blob = pickle.dumps(p)
    f.write_text("not MJCF")
    q = pickle.loads(blob)
    np.testing.assert_array_equal(stepped(q), stepped(p))


def test_pickle_round_trip_and_gc_in_a_fresh_process(tmp_path):
    out = run_clean("""
        import copy, gc, pickle
        import numpy as np
        from urvm_mj import Plant
        p = Plant(); p.step(n=5)
        q = pickle.loads(pickle.dumps(p)); del q; gc.collect()
        p.step(n=10)                                  # once a segfault
        r = pickle.loads(pickle.dumps(p))             # once a double free at exit
        c = copy.deepcopy(p)
        a = p.step(voltage=[5, 5, 0, 0], n=50).as_vector()
        print(np.array_equal(a, r.step(voltage=[5, 5, 0, 0], n=50).as_vector()),
              np.array_equal(a, c.step(voltage=[5, 5, 0, 0], n=50).as_vector()))
    """, tmp_path)
    assert out.split() == ["True", "True"]


def test_a_plant_through_a_spawn_pool_and_a_divergence_back(tmp_path):
    out = run_clean("""
        import multiprocessing as mp
        import numpy as np
        from urvm_mj import Plant, SimulationDiverged

        def advance(p):
            return p.step(voltage=[5, 5, 0, 0], n=40)

        def diverge(p):
            p.set_state(nu=[0, 0, 0, 1e154, 0, 0])
            p.step(n=5)

        if __name__ == "__main__":
            p = Plant(); p.step(n=3)
            with mp.get_context("spawn").Pool(1) as pool:
                s = pool.apply_async(advance, (p,)).get(timeout=120)
                try:
                    pool.apply_async(diverge, (p,)).get(timeout=120)
                    print("no error")
                except SimulationDiverged as e:
                    print("diverged", e.t > 0, np.all(np.isfinite(e.last_state.nu)))
            print(np.array_equal(s.as_vector(), p.step(voltage=[5, 5, 0, 0], n=40).as_vector()))
    """, tmp_path)
    assert out.split() == ["diverged", "True", "True", "True"]


def test_simulation_diverged_pickles():
    s = State(t=0.5, eta=np.arange(6.0), nu=np.ones(6), q=[0.1], qd=[0.2], omega=[1.0], ua=[0.0])
    e = SimulationDiverged(0.501, s, "non-finite accelerations")
    f = pickle.loads(pickle.dumps(e))
    assert type(f) is SimulationDiverged and str(f) == str(e)
    assert f.t == e.t and f.why == e.why
    np.testing.assert_array_equal(f.last_state.as_vector(), s.as_vector())
    assert not f.last_state.eta.flags.writeable   # an unpickled State is a State (read-only arrays)
