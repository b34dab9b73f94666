"""The data files shipped inside the package: the MJCF models of the top-level ``mjcf/`` folder.

The build maps ``mjcf/`` to ``urvm_mj/mjcf`` (pyproject ``[tool.setuptools.package-dir]``); it holds
data only, so it is found with ``importlib.resources`` wherever the package is installed (site-packages,
an editable install, a wheel), never relative to the working directory.
"""
import atexit
import contextlib
import functools
from importlib import resources
from pathlib import Path

MJCF_PACKAGE = "urvm_mj.mjcf"

_extracted = contextlib.ExitStack()   # files a zipped install had to extract: removed at exit
atexit.register(_extracted.close)


def _mjcf_folder():
    try:
        return resources.files(MJCF_PACKAGE)
    except ModuleNotFoundError:
        # An editable install (pip install -e .): setuptools' editable finder maps urvm_mj.mjcf to the
        # checkout's mjcf/ but cannot import a folder without __init__.py nested in a package. There
        # urvm_mj/ is the checkout's own folder, so the mapped folder is its sibling.
        folder = Path(__file__).resolve().parent.parent / "mjcf"
        if not folder.is_dir():
            raise FileNotFoundError(f"the shipped MJCF folder is missing: neither {MJCF_PACKAGE} is "
                                    f"installed nor is there a checkout folder {folder}") from None
        return folder


def shipped_mjcf() -> list:
    """Names of the shipped MJCF files, e.g. ``['urvm-native.xml', 'urvm.xml']``."""
    return sorted(f.name for f in _mjcf_folder().iterdir() if f.name.endswith(".xml"))


@functools.lru_cache(maxsize=None)
def mjcf_path(name: str = "urvm.xml") -> Path:
    """A real filesystem path of the shipped MJCF ``name`` (what ``mujoco.MjSpec.from_file`` needs).

    On an ordinary install this is the file itself, so ``<include>`` of a sibling file works."""
    res = _mjcf_folder() / name
    if not res.is_file():
        raise FileNotFoundError(f"no shipped MJCF named {name!r}; shipped: {shipped_mjcf()}")
    return Path(_extracted.enter_context(resources.as_file(res)))
