"""``URVM_MJ_NATIVE_LIBRARY`` (urvm_mj.native.library_path): the plugin library a process loads.

.ci/sanitize points it at an AddressSanitizer build; these tests check that the library named is
the one MuJoCo and ctypes actually map, and that a wrong name is refused naming the variable.
"""
import os
import subprocess
import sys

import pytest

import urvm_mj.native as native
from urvm_mj.plant import backends

requires_native = pytest.mark.skipif(not backends.native_available()[0], reason="native plugin unavailable")
linux = pytest.mark.skipif(not os.path.exists("/proc/self/maps"), reason="needs /proc/self/maps")


@requires_native
@linux
def test_the_library_named_is_the_one_mapped():
    native.load()
    path = native.library_path()
    override = os.environ.get(native.LIBRARY_ENV)
    if override:
        assert path == os.path.abspath(override)
    maps = open("/proc/self/maps").read()
    assert path in maps
    mapped = {line.split()[-1] for line in maps.splitlines() if "_urvm_hydro" in line}
    assert mapped == {path}, f"more than one plugin library mapped: {sorted(mapped)}"


def _run(code, **env):
    e = dict(os.environ, **env)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=e, timeout=120)


def test_a_missing_library_is_refused_naming_the_variable(tmp_path):
    missing = str(tmp_path / "nothing.so")
    r = _run("import urvm_mj.native as n; ok, why = n.available(); print(ok); print(why)\n"
             "from urvm_mj import Plant\n"
             "try:\n    Plant(backend='native')\nexcept RuntimeError as e:\n    print('refused:', e)\n",
             URVM_MJ_NATIVE_LIBRARY=missing)
    assert r.returncode == 0, r.stderr
    out = r.stdout.splitlines()
    assert out[0] == "False" and native.LIBRARY_ENV in out[1] and missing in out[1]
    assert out[2].startswith("refused:") and native.LIBRARY_ENV in out[2]


@requires_native
@linux
def test_a_copy_of_the_library_is_loaded_from_where_the_variable_says(tmp_path):
    native.load()
    copy = tmp_path / "copy_of_plugin.so"
    copy.write_bytes(open(native.library_path(), "rb").read())
    r = _run("import urvm_mj.native as n; from urvm_mj import Plant\n"
             "p = Plant(backend='native'); p.step(n=10)\n"
             "print(n.library_path()); print(str(n.library_path()) in open('/proc/self/maps').read())",
             URVM_MJ_NATIVE_LIBRARY=str(copy))
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == [str(copy), "True"]
