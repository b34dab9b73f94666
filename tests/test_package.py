"""The installed package works from any directory: every package folder of the checkout is shipped
(the explicit list in pyproject.toml), viz/ and mjcf/ are mapped into it, the models load."""
import json
import subprocess
import sys
import textwrap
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


def test_viz_imports_from_a_checkout_that_was_never_installed(tmp_path):
    """``PYTHONPATH=checkout python -c "import urvm_mj.viz"`` with no urvm-mj installed: the child runs
    without site processing (``-S -s -E``: no .pth, so no editable finder and no installed urvm_mj),
    with only the dependencies' folders and the checkout on its path. urvm_mj.viz must then be the
    checkout's viz/ (urvm_mj.checkout), its submodules and its absolute imports of urvm_mj with it."""
    deps = [p for p in sys.path if p.endswith(("site-packages", "dist-packages"))]
    code = textwrap.dedent(f"""
        import json, sys
        sys.path[:0] = [{str(CHECKOUT)!r}]
        sys.path += {deps!r}
        import urvm_mj.viz, urvm_mj.viz.time_series
        print(json.dumps({{"urvm_mj": urvm_mj.__file__, "viz": urvm_mj.viz.__file__,
                          "time_series": urvm_mj.viz.time_series.__file__,
                          "finders": [type(f).__name__ for f in sys.meta_path],
                          "record": urvm_mj.viz.record.__module__}}))
    """)
    out = subprocess.run([sys.executable, "-S", "-s", "-E", "-c", code], cwd=tmp_path, capture_output=True,
                         text=True)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout)
    assert got["urvm_mj"] == str(CHECKOUT / "urvm_mj" / "__init__.py")
    assert got["viz"] == str(CHECKOUT / "viz" / "__init__.py")
    assert got["time_series"] == str(CHECKOUT / "viz" / "time_series.py")
    assert got["record"] == "urvm_mj.viz.recording"
    assert "CheckoutFinder" in got["finders"] and not any("Editable" in f for f in got["finders"])


def test_the_checkout_finder_stays_out_of_an_installed_package(tmp_path):
    """An installed urvm_mj has no pyproject.toml and viz/ beside it: no finder is added there."""
    from urvm_mj import checkout
    assert checkout.is_checkout(CHECKOUT)
    (tmp_path / "urvm_mj").mkdir()
    assert not checkout.is_checkout(tmp_path)
    (tmp_path / "viz").mkdir()
    (tmp_path / "viz" / "__init__.py").write_text("")
    assert not checkout.is_checkout(tmp_path)     # a stray viz/ package beside it is not a checkout
