"""Native-only halves of the error checks (the Plant-level ones run on both backends in
tests/plant/test_errors.py): the C-level current API and the C step loop."""
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from urvm_mj import Plant

U = dict(tau=[0.5, 0.2, -0.3], voltage=[5.0, 5.0, 1.0, -1.0])


def test_native_set_current_with_its_return_value_dropped(tmp_path):
    script = tmp_path / "s.py"
    script.write_text(textwrap.dedent("""
        import gc
        import mujoco
        import numpy as np
        import urvm_mj.native as native
        from urvm_mj.plant.model_io import load_spec
        native.load()
        spec, _ = load_spec(None)
        native.attach(spec)
        m = spec.compile()
        d = mujoco.MjData(m)
        calls = []
        native.set_current(m, d, lambda t: (calls.append(t) or np.array([0.3, 0, 0]), np.zeros(3)))
        gc.collect()
        for _ in range(20):
            mujoco.mj_step(m, d)
        native.raise_current_error(m, d)
        for k in range(100):    # replacing it keeps one callback and one finalizer per data
            native.set_current(m, d, lambda t: (np.zeros(3), np.zeros(3)))
        kept = (len(native._CALLBACKS), len(native._FINALIZERS))
        del d
        gc.collect()
        print(len(calls) > 20, kept, len(native._CALLBACKS), len(native._FINALIZERS))
    """))
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    assert r.stdout.split() == ["True", "(1,", "1)", "0", "0"]   # called, and forgotten with its data


def test_native_steps_run_in_chunks_of_a_c_int(monkeypatch):
    from urvm_mj import native
    a = Plant().step(**U, n=10)
    monkeypatch.setattr(native, "_CHUNK", 3)
    p = Plant()
    np.testing.assert_array_equal(p.step(**U, n=10).as_vector(), a.as_vector())
    assert p.time == pytest.approx(0.010, abs=1e-15)
    assert native.step_n(p.model, p.data, np.int64(4)) == 4
    with pytest.raises(ValueError, match="step_n: n"):
        native.step_n(p.model, p.data, 2**31 + 0.5)
