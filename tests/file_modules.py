"""Importing a helper module by its path (shipped scripts and test helpers that are not packages)."""
import importlib.util


def load(path, name):
    """The module at ``path``, imported under ``name`` (distinct names keep two loads apart)."""
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
