"""``urvm_mj.viz`` from a source checkout that was never installed.

The build maps the checkout's top-level ``viz/`` folder into the package as ``urvm_mj.viz``
(pyproject ``[tool.setuptools.package-dir]``): an installed or editable urvm-mj finds it through
that mapping. A checkout put on ``PYTHONPATH`` has no mapping, so ``import urvm_mj.viz`` would fail;
``install()`` then adds a finder, last on ``sys.meta_path`` (an installed mapping wins), that finds
``urvm_mj.viz`` in the checkout's ``viz/`` -- the same files, no copy and no symlink. The viz modules
import the rest of the package absolutely (``from urvm_mj.records import ...``), so tools that read
``viz/`` as a folder of its own resolve them too. tests/test_package.py checks the import from a
checkout with no urvm-mj installed.
"""
import importlib.abc
import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent          # the checkout, when this is one
MAPPED = {"urvm_mj.viz": ROOT / "viz"}                  # as pyproject's package-dir


def is_checkout(root=ROOT):
    """Whether ``root`` is a source checkout of urvm-mj (its pyproject.toml beside urvm_mj/ and viz/)."""
    return (root / "pyproject.toml").is_file() and (root / "viz" / "__init__.py").is_file()


class CheckoutFinder(importlib.abc.MetaPathFinder):
    """Finds the packages of ``MAPPED`` in the checkout's folders (their submodules then come from the
    package's ``__path__`` as usual)."""

    def find_spec(self, fullname, path=None, target=None):
        folder = MAPPED.get(fullname)
        if folder is None or not (folder / "__init__.py").is_file():
            return None
        return importlib.util.spec_from_file_location(fullname, folder / "__init__.py",
                                                      submodule_search_locations=[str(folder)])


def install():
    """Add the finder once, and only in a checkout (an installed package has no ``viz/`` beside it)."""
    if is_checkout() and not any(isinstance(f, CheckoutFinder) for f in sys.meta_path):
        sys.meta_path.append(CheckoutFinder())
