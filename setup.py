"""Build of urvm-mj's native MuJoCo plugin (``urvm.hydro``) against the installed ``mujoco`` wheel.

All metadata lives in pyproject.toml; this file only adds the C plugin. It is compiled as a plain
shared library (no Python API) with the headers of the ``mujoco`` wheel present at build time
(``[build-system] requires`` pins the same MuJoCo as the runtime dependency) and linked against
that wheel's ``libmujoco`` by soname, so a different MuJoCo at run time is detected and refused
(``urvm_mj.native``) instead of crashing. Without a C compiler the build is skipped and
urvm-mj falls back to its Python layer (``Plant(backend="python")``).
"""
import glob
import os

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext


def _mujoco_dir():
    import mujoco  # the build requirement, same version as the runtime pin
    return os.path.dirname(mujoco.__file__)


class BuildPlugin(build_ext):
    """Compile urvm_mj/native/src/*.c into urvm_mj/native/_urvm_hydro*.so against the mujoco wheel."""

    def build_extension(self, ext):
        mj = _mujoco_dir()
        libs = sorted(glob.glob(os.path.join(mj, "libmujoco.so*"))
                      + glob.glob(os.path.join(mj, "libmujoco*.dylib")))
        if not libs:
            raise RuntimeError(f"no libmujoco shared library in the mujoco wheel at {mj}")
        ext.include_dirs = [os.path.join(mj, "include"), os.path.join("urvm_mj", "native", "src")]
        ext.extra_compile_args = ["-std=c11", "-O3", "-fno-math-errno", "-pthread"]
        origin = "@loader_path" if libs[0].endswith(".dylib") else "$ORIGIN"
        ext.extra_link_args = [libs[0], f"-Wl,-rpath,{origin}/../../mujoco", "-lm", "-pthread"]
        super().build_extension(ext)

    def get_export_symbols(self, ext):
        return []  # a MuJoCo plugin, not a Python module: no PyInit_ symbol


setup(
    ext_modules=[Extension("urvm_mj.native._urvm_hydro",
                           # every C unit of the library, in a fixed order (the build is reproducible)
                           sources=sorted(glob.glob("urvm_mj/native/src/*.c")),
                           depends=sorted(glob.glob("urvm_mj/native/src/*.h")),
                           optional=True)],
    cmdclass={"build_ext": BuildPlugin},
)
