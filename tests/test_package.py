"""The installed package works from any directory: every package folder of the checkout is shipped
(the explicit list in pyproject.toml), viz/ and mjcf/ are mapped into it, the models load."""
import json
import subprocess
import sys
from pathlib import Path

CHECKOUT = Path(__file__).resolve().parent.parent
MAPPED = {"urvm_mj": CHECKOUT / "urvm_mj", "urvm_mj.viz": CHECKOUT / "viz"}


def _run_elsewhere(tmp_path, code):
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return out.stdout


def _source_packages():
    names = set()
    for name, root in MAPPED.items():
        for init in root.rglob("__init__.py"):
            rel = init.parent.relative_to(root).parts
            if "__pycache__" not in rel:
                names.add(".".join((name, *rel)))
    return sorted(names)


def test_import_from_another_directory_finds_the_shipped_model(tmp_path):
    code = ("import urvm_mj; from urvm_mj.plant.model_io import default_mjcf; p = urvm_mj.Plant(); "
            "print(default_mjcf().is_file(), p.n_joints, p.n_thrusters)")
    assert _run_elsewhere(tmp_path, code).split() == ["True", "3", "4"]


def test_every_package_folder_is_installed(tmp_path):
    """A package folder missing from pyproject's list would import here from the checkout only."""
    names = _source_packages()
    assert "urvm_mj.viz" in names and "urvm_mj.control" in names
    code = ("import importlib, json, sys; "
            f"print(json.dumps({{n: importlib.import_module(n).__file__ for n in {names!r}}}))")
    found = json.loads(_run_elsewhere(tmp_path, code))
    assert sorted(found) == names
    assert all(f is not None for f in found.values())


def test_the_shipped_models_are_the_checkout_mjcf_folder(tmp_path):
    code = ("import json; from urvm_mj.resources import mjcf_path, shipped_mjcf; "
            "print(json.dumps({n: mjcf_path(n).read_text() for n in shipped_mjcf()}))")
    shipped = json.loads(_run_elsewhere(tmp_path, code))
    source = {p.name: p.read_text() for p in (CHECKOUT / "mjcf").glob("*.xml")}
    assert {"urvm.xml", "urvm-native.xml"} <= set(source)
    assert shipped == source


def test_no_symlinks_and_mjcf_holds_data_only():
    links = [str(p) for d in ("urvm_mj", "viz", "mjcf") for p in (CHECKOUT / d).rglob("*") if p.is_symlink()]
    assert links == []
    assert sorted(p.name for p in (CHECKOUT / "mjcf").glob("*.py")) == []
