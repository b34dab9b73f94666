"""Both backends built, stepped and freed from many threads at once.

MuJoCo's passive/actuator callbacks are process-global; the Python layer's are routed by model
(``urvm_mj.plant.dispatch``), so a Python-backend Plant in one thread can never disturb a native
Plant, a ``mujoco.rollout`` or a compilation in another, and every trajectory equals its serial run
bit for bit. Mixing the backends across threads once crashed the interpreter, so those runs happen in
subprocesses.
"""
import copy
import os
import subprocess
import sys
import textwrap
import threading

import mujoco
import numpy as np
import pytest
from mujoco import rollout
from native_build import require_native

from urvm_mj import Plant
from urvm_mj.hydro import Step
from urvm_mj.plant import dispatch
from urvm_mj.plant.threads import ConcurrentUse, held_by_another_thread


@pytest.fixture(autouse=True)
def plant_backend():
    """These tests choose their backends themselves (overrides the folder's run-on-both fixture)."""
    return None


@pytest.fixture
def native():
    require_native()   # skip, or fail under CI


def _inputs(k):
    """Distinct inputs per plant, so that a plant computing with another's layer would show."""
    return dict(tau=[1.0 - 0.01 * k, 0.2, -0.3 + 0.002 * k], voltage=[5.0, 5.0 - 0.02 * k, 0.0, 1.0])


def _trajectory(backend, k, n_steps, integrator="euler"):
    p = Plant(backend=backend, integrator=integrator, current=Step((0.2, 0.0, 0.0), start=0.002, ramp=0.004))
    out = []
    for _ in range(n_steps):
        s = p.step(**_inputs(k))
        out.append(np.concatenate((s.eta, s.nu, s.q, s.qd, s.omega, s.ua, [s.t])))
    return np.array(out)


def _in_threads(jobs, n_threads):
    """Run ``jobs`` (callables) on ``n_threads`` threads started together; results in job order."""
    results, errors = [None] * len(jobs), []
    barrier = threading.Barrier(n_threads)

    def worker(w):
        barrier.wait()
        for j in range(w, len(jobs), n_threads):
            try:
                results[j] = jobs[j]()
            except BaseException as e:   # noqa: BLE001 - reported below with the job number
                errors.append((j, e))
    threads = [threading.Thread(target=worker, args=(w,)) for w in range(n_threads)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, f"jobs failed in threads: {errors}"
    return results


def _run_script(code, env=None):
    full_env = dict(os.environ, **(env or {}))
    r = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                       timeout=600, env=full_env)
    assert r.returncode == 0, f"rc {r.returncode}\nstdout: {r.stdout}\nstderr: {r.stderr}"
    assert r.stderr == "", r.stderr
    return r.stdout


def test_mixed_backends_in_threads(native):
    """A native and a Python-backend Plant stepped in two threads, three times in one process, plus
    the same against serial runs: no "ERROR: Python exception raised", nothing on stderr, both
    trajectories equal to serial ones."""
    out = _run_script("""
        import threading
        import numpy as np
        from urvm_mj import Plant

        def run_a(p):
            return [p.step(tau=[1, .2, -.3], voltage=[5, 5, 0, 0]).nu.copy() for _ in range(200)][-1]

        def run_b(p):
            return [p.step(tau=[.5, 0, 0], voltage=[8, 0, 3, 3]).nu.copy() for _ in range(3000)][-1]

        ref_a, ref_b = run_a(Plant(backend="python")), run_b(Plant(backend="native"))
        for _ in range(3):
            pa, pb = Plant(backend="python"), Plant(backend="native")
            res = {}
            A = threading.Thread(target=lambda: res.__setitem__("a", run_a(pa)))
            B = threading.Thread(target=lambda: res.__setitem__("b", run_b(pb)))
            A.start(); B.start(); A.join(); B.join()
            assert np.array_equal(res["a"], ref_a), (res["a"], ref_a)
            assert np.array_equal(res["b"], ref_b), (res["b"], ref_b)
        # two python-backend Plants constructed in two threads at once (compiled while the other builds)
        built = []
        ts = [threading.Thread(target=lambda: built.append(Plant(backend="python"))) for _ in range(2)]
        [t.start() for t in ts]; [t.join() for t in ts]
        assert len(built) == 2
        print("ok")
    """)
    assert out.strip() == "ok"


def test_python_plants_in_threads_equal_serial():
    n = 150
    serial = [_trajectory("python", k, n) for k in range(2)]
    threaded = _in_threads([lambda k=k: _trajectory("python", k, n) for k in range(2)], 2)
    for k in range(2):
        diff = np.max(np.abs(threaded[k] - serial[k]))
        assert np.array_equal(threaded[k], serial[k]), f"plant {k}: max diff {diff}"


def test_8_threads_x_20_python_plants_created_stepped_dropped_equal_serial():
    """8 threads x 20 Python-backend Plants, each created, stepped and dropped inside its
    thread while the others do the same: no error, every result bit-equal to its serial run."""
    n_threads, per_thread, n_steps = 8, 20, 8
    jobs = [lambda k=k: _trajectory("python", k, n_steps) for k in range(n_threads * per_thread)]
    serial = [job() for job in jobs]
    threaded = _in_threads(jobs, n_threads)
    for k, (a, b) in enumerate(zip(threaded, serial)):
        assert np.array_equal(a, b), f"plant {k} differs from its serial run by {np.max(np.abs(a - b))}"


def test_native_and_python_plants_and_a_rollout_concurrently(native):
    """Native Plants, Python Plants and a 2-thread mujoco.rollout batch of the native model, all at
    once, each equal to its serial run."""
    n_steps = 60
    m = Plant(backend="native", integrator="euler").model
    d0 = mujoco.MjData(m)
    mujoco.mj_forward(m, d0)
    init = np.zeros((8, mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS)))
    for i in range(8):
        d0.qvel[0] = 0.05 * i
        mujoco.mj_getState(m, d0, init[i], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    ctrl = np.zeros((8, 200, m.nu))
    ctrl[:, :, -4:] = 5.0

    def batch():
        datas = [mujoco.MjData(m) for _ in range(2)]
        state, _ = rollout.rollout(m, datas, init, ctrl, nstep=200)
        return state

    jobs = ([lambda k=k: _trajectory("python", k, n_steps) for k in range(3)]
            + [lambda k=k: _trajectory("native", k, 10 * n_steps) for k in range(3)] + [batch])
    serial = [job() for job in jobs]
    threaded = _in_threads(jobs, len(jobs))
    for k, (a, b) in enumerate(zip(threaded, serial)):
        assert np.array_equal(a, b), f"job {k} differs from its serial run"


@pytest.mark.parametrize("backend", ["python", "native"])
def test_plants_built_in_threads_while_others_step(backend):
    """Compilation (MuJoCo runs the passive stage on temporary models) in some threads while
    Python-backend Plants step in others: every build succeeds, every trajectory is the serial one."""
    if backend == "native":
        require_native()
    n = 120
    serial = [_trajectory("python", k, n) for k in range(2)]
    built = []

    def build():
        for _ in range(6):
            built.append(Plant(backend=backend).n_joints)
        return None

    steppers = [lambda: _trajectory("python", 0, n), lambda: _trajectory("python", 1, n)]
    res = _in_threads([steppers[0], build, steppers[1], build], 4)
    assert built == [3] * 12
    assert np.array_equal(res[0], serial[0]) and np.array_equal(res[2], serial[1])


def test_python_fallback_without_the_native_library():
    """Without the plugin library (no compiler at install time) the Python layer installs its own
    callbacks under one process lock: Plants in threads, and compiling while others step, stay
    correct and quiet."""
    out = _run_script("""
        import threading
        import warnings
        import numpy as np
        from urvm_mj import Plant
        from urvm_mj.plant import dispatch, backends
        from urvm_mj.plant.mjcf_options import MJCFOptionOverridden
        assert not backends.native_available()[0] and not dispatch.c_dispatch()
        # Euler (fast) over urvm.xml's RK4 is said with a warning; the quiet asked for here is the threads'
        warnings.simplefilter("ignore", MJCFOptionOverridden)

        def traj(k):
            p = Plant(integrator="euler")
            u = dict(tau=[1 - 0.1 * k, .2, -.3], voltage=[5, 5 - k, 0, 0])
            return np.array([p.step(**u).nu for _ in range(80)])

        serial = [traj(k) for k in range(3)]
        res = [None] * 3
        ts = [threading.Thread(target=lambda k=k: res.__setitem__(k, traj(k))) for k in range(3)]
        ts.append(threading.Thread(target=lambda: [Plant() for _ in range(5)]))
        [t.start() for t in ts]; [t.join() for t in ts]
        assert all(np.array_equal(a, b) for a, b in zip(res, serial))

        built = []   # a Plant compiled from inside a callback (the lock is this thread's already)
        def current(t):
            if not built:
                built.append(Plant())
            return np.zeros(3), np.zeros(3)
        Plant(current=current).step(n=2)
        assert len(built) == 1
        print("ok")
    """, env={"URVM_MJ_NATIVE_LIBRARY": "/nonexistent/urvm_hydro.so"})
    assert out.strip() == "ok"


def test_a_raising_current_surfaces_from_the_python_step_and_leaves_the_state():
    """An exception in a current function, raised inside MuJoCo's callbacks, comes out of the step
    that called it as itself; nothing is printed; the plant keeps its pre-step state."""
    out = _run_script("""
        import numpy as np
        from urvm_mj import Plant
        calls = {"n": 0}

        def current(t):
            calls["n"] += 1
            if t > 0.0025:
                return 1 / 0
            return np.zeros(3), np.zeros(3)

        p = Plant(backend="python", current=current)
        p.step(n=2)
        before = p.state
        try:
            p.step(n=3)
        except ZeroDivisionError:
            pass
        else:
            raise AssertionError("no ZeroDivisionError")
        after = p.state
        assert after.t == before.t and np.array_equal(after.nu, before.nu), (before, after)
        print("ok")
    """)
    assert out.strip() == "ok"


def test_a_foreign_mjcb_passive_is_refused_by_name(native):
    """A user's own mjcb_passive would run on every model (and fails MuJoCo's compilation with an
    anonymous "Python exception raised"): refused before compiling, naming the slot and the fix."""
    out = _run_script("""
        import mujoco
        from urvm_mj import Plant
        mujoco.set_mjcb_passive(lambda m, d: None)
        try:
            Plant(backend="python")
        except ValueError as e:   # compile_spec's error, carrying the dispatcher's reason
            assert "mjcb_passive holds another callback" in str(e) and "set_mjcb_passive(None)" in str(e), e
            print("ok")
    """)
    assert out.strip() == "ok"


def test_an_unattached_mjdata_of_a_python_model_is_an_error_not_dry_physics(native):
    p = Plant(backend="python")
    d = mujoco.MjData(p.model)
    with pytest.raises(RuntimeError, match="not attached"):
        with dispatch.callbacks():
            mujoco.mj_forward(p.model, d)
    assert not np.all(np.isfinite(d.qfrc_passive))
    p.layer.attach(d)
    with dispatch.callbacks():
        mujoco.mj_forward(p.model, d)
        mujoco.mj_forward(p.model, p.data)
    assert np.array_equal(d.qacc, p.data.qacc)


def test_freed_python_plants_leave_the_dispatcher(native):
    """A Python-backend Plant routes its model while alive and not after (the registry holds 4096
    models: built-and-dropped Plants must not fill it)."""
    import gc

    from urvm_mj.native import dispatcher
    plants = [Plant(backend="python") for _ in range(5)]
    addresses = [p.model._address for p in plants]
    assert all(dispatcher.registered(a) for a in addresses)
    native_plant = Plant(backend="native")
    assert not dispatcher.registered(native_plant.model._address)
    del plants
    gc.collect()
    assert not any(dispatcher.registered(a) for a in addresses)


def test_one_plant_used_by_a_second_thread_at_the_same_time_is_refused_naming_it():
    """While one thread is inside a call on a Plant, every call of another thread that touches its
    MuJoCo state (step, forward, set_state, reset, copy) raises ConcurrentUse naming the Plant and
    changes nothing; once the first thread is done, the second may use it."""
    calls = (lambda p: p.step(n=3), Plant.forward, lambda p: p.set_state(q=[0.1, 0, 0]), Plant.reset,
             copy.deepcopy, Plant.accelerations)
    for backend in ("python",) + (("native",) if dispatch.c_dispatch() else ()):
        p = Plant(backend=backend)
        before = p.state.as_vector()
        with held_by_another_thread(p.guard):
            for call in calls:
                with pytest.raises(ConcurrentUse, match=r"^Plant: called from thread .* while thread "
                                                        r"'holder' is inside a call on the same Plant"):
                    call(p)
        assert np.array_equal(p.state.as_vector(), before)
        p.step(n=3)          # handed over: fine


def test_one_native_plant_stepped_by_two_threads_is_an_error_not_a_crash(native):
    """The race itself (it killed the process with SIGSEGV before): every thread either finishes or
    gets ConcurrentUse; the process lives and says nothing else."""
    out = _run_script("""
        import threading
        from urvm_mj import Plant
        from urvm_mj.plant.threads import ConcurrentUse
        p = Plant(backend="native")
        got = []
        def work():
            try:
                for _ in range(300):
                    p.step(voltage=[5, 5, 0, 0], n=20)
                got.append("done")
            except ConcurrentUse as e:
                got.append("refused" if "the same Plant" in str(e) else repr(e))
        ts = [threading.Thread(target=work) for _ in range(2)]
        [t.start() for t in ts]; [t.join() for t in ts]
        assert sorted(set(got)) <= ["done", "refused"] and len(got) == 2, got
        print("ok")
    """)
    assert out.strip() == "ok"
