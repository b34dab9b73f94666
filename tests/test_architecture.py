"""The package doors, read statically from the source (ast, nothing imported).

Nodes are the subpackages of urvm_mj (plant, native, hydro, thrusters, model, control, experiments,
env, viz, bench, ...) and its top-level modules (state, spatial3, checks, records, scenarios, ...);
``urvm_mj`` itself is the root facade. An import of ``urvm_mj.X...`` (absolute or relative, at module
level or inside a function) is an edge to node X. The suite fails on

  (a) an import cycle between nodes,
  (b) an edge the door table (DOORS) does not allow, or a node missing from it,
  (c) a private name of another node: ``from X import _name``, ``module._name`` on an imported module
      of another node, or ``obj._name`` where ``_name`` is an attribute only another node defines
      (``self._name = ...``): such a node must expose a public accessor instead,
  (d) an import cycle between modules, inside a subpackage too (``a.py`` imports ``b.py`` imports
      ``a.py``): with (e), such a circle would have to be dodged by an import placed in a function,
  (e) an import inside a function (or method, or a nested block or function of one) of anything but an
      optional dependency (``OPTIONAL``): the package's own modules and its required dependencies are
      imported at module level, so that a circle between modules cannot hide in a function body and
      the imports of a module are the list at its top.

Each failure prints the offending file:line, so the fix is where the message points.
"""
import ast
import os
from collections import defaultdict
from pathlib import Path

import pytest

CHECKOUT = Path(__file__).resolve().parent.parent
ROOTS = {"urvm_mj": CHECKOUT / "urvm_mj", "urvm_mj.viz": CHECKOUT / "viz"}   # viz/ is mapped in by the build

FOUNDATION = {"state", "spatial3", "checks", "resources", "plotting"}   # data, geometry, checks, files, plots
LAWS = FOUNDATION | {"hydro", "thrusters"}                   # the force laws (pure functions) and currents
ANY = None
DOORS = {   # node -> the nodes it may import
    "state": set(),
    "spatial3": set(),
    "checks": set(),
    "resources": set(),
    "plotting": set(),
    "data": LAWS,   # the shipped data and its conversion scripts (derive_mjcf.py fits thrusters)
    "hydro": FOUNDATION,
    "thrusters": FOUNDATION | {"hydro"},
    "model": LAWS,
    "control": LAWS | {"model", "native"},   # native: the compiled controller in the plugin's library
    "native": LAWS,
    "plant": LAWS | {"native", "model"},
    "batch": FOUNDATION | {"plant", "native"},
    "records": FOUNDATION,
    "scenarios": FOUNDATION,
    "experiments": LAWS | {"plant", "model", "control", "records", "scenarios", "viz", "loop"},
    "viz": LAWS | {"plant", "records"},
    "loop": LAWS | {"plant", "model", "control", "native", "records", "scenarios"},   # the compiled loop
    "env": LAWS | {"plant", "model", "control", "scenarios", "loop", "native"},
    "studies": LAWS | {"model", "control", "loop", "records", "scenarios", "native", "experiments"},
    "identify": LAWS | {"model", "experiments"},   # fits a model by replaying trials (pool_replay)
    "bench": LAWS | {"plant", "model", "control", "loop", "env", "experiments", "scenarios", "viz"},
    "cli": {"urvm_mj", "experiments", "studies", "identify", "bench", "viz"},   # ``urvm-mj ...``
    "checkout": set(),   # urvm_mj.viz from a never-installed source checkout (a finder)
    "urvm_mj": {"checkout", "model", "plant", "state"},   # the root facade (``from urvm_mj import Plant``)
}
# What a function may import: the optional dependencies, i.e. the extras of pyproject.toml (not in
# [project] dependencies: matplotlib, ray, gymnasium, shimmy, scipy, rosbags, yaml, pinocchio) and the
# two heavy ones the package keeps off its import path where it can (rerun, pyarrow). Top-level names.
OPTIONAL = {"matplotlib", "ray", "gymnasium", "shimmy", "scipy", "rosbags", "yaml", "pinocchio", "rerun",
            "pyarrow"}
ONLY_FROM = {("experiments", "viz"): {"urvm_mj.experiments.runner"},    # the runner hands results to viz
             # a study's folders and replays are claimed as the experiments' output folders are
             ("studies", "experiments"): {"urvm_mj.studies.run", "urvm_mj.studies.results"}}


# -- the checker ------------------------------------------------------------------------------------
def modules(roots):
    """{dotted module name: (path, is_package)} of every .py file under the roots (no symlinks)."""
    out = {}
    for pkg, root in roots.items():
        for folder, dirs, files in os.walk(root):
            dirs[:] = sorted(d for d in dirs if d != "__pycache__" and not (Path(folder) / d).is_symlink())
            rel = Path(folder).relative_to(root).parts
            for f in sorted(files):
                if f.endswith(".py"):
                    parts = (*rel, f[:-3]) if f != "__init__.py" else rel
                    out[".".join((pkg, *parts))] = (Path(folder) / f, f == "__init__.py")
    return out


def node_of(module):
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def _private(name):
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _from_base(module, is_package, imp):
    if not imp.level:
        return imp.module
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[:len(base) - (imp.level - 1)]
    return ".".join(base + ([imp.module] if imp.module else []))


def _self_attributes(tree):
    """Private names this module defines on objects: ``self._x = ...`` (also augmented/annotated)."""
    names = set()
    for n in ast.walk(tree):
        targets = (n.targets if isinstance(n, ast.Assign) else
                   [n.target] if isinstance(n, (ast.AugAssign, ast.AnnAssign)) else [])
        for t in targets:
            for a in ast.walk(t):
                if (isinstance(a, ast.Attribute) and isinstance(a.value, ast.Name) and a.value.id == "self"
                        and _private(a.attr)):
                    names.add(a.attr)
    return names


def _dotted(expr):
    parts = []
    while isinstance(expr, ast.Attribute):
        parts.append(expr.attr)
        expr = expr.value
    if isinstance(expr, ast.Name):
        return ".".join([expr.id, *reversed(parts)])
    return None


def analyse(roots):
    """(edges {node: {node: [where]}}, private-name violations [str]) of the tree under ``roots``."""
    mods = modules(roots)
    trees = {m: ast.parse(p.read_text(), filename=str(p)) for m, (p, _) in mods.items()}
    defined = defaultdict(set)   # private attribute name -> nodes that define it on self
    for m, tree in trees.items():
        for name in _self_attributes(tree):
            defined[name].add(node_of(m))
    edges = defaultdict(lambda: defaultdict(list))
    private = []
    for m, tree in trees.items():
        path, is_package = mods[m]
        src = node_of(m)
        bound = {}   # local name -> module it refers to (for module._name reads)

        def where(n, path=path):
            return f"{path.relative_to(CHECKOUT) if CHECKOUT in path.parents else path}:{n.lineno}"

        for n in ast.walk(tree):
            if isinstance(n, ast.Import):
                for a in n.names:
                    if a.name.split(".")[0] == "urvm_mj":
                        edges[src][node_of(a.name)].append((where(n), m))
                        if a.asname:
                            bound[a.asname] = a.name
                        else:
                            bound["urvm_mj"] = "urvm_mj"
            elif isinstance(n, ast.ImportFrom):
                base = _from_base(m, is_package, n)
                if not base or base.split(".")[0] != "urvm_mj":
                    continue
                for a in n.names:
                    target = f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base
                    dst = node_of(target)
                    edges[src][dst].append((where(n), m))
                    if target != base:
                        bound[a.asname or a.name] = target
                    hidden = [x for x in (*target.split(".")[2:], a.name) if _private(x)]
                    if hidden and dst != src:
                        private.append(f"{where(n)}: from {base} import {a.name} (private to {dst})")
        for n in ast.walk(tree):
            if not (isinstance(n, ast.Attribute) and _private(n.attr)):
                continue
            chain = _dotted(n.value)
            head = chain.split(".")[0] if chain else None
            if head in bound:   # module._name, or package.module._name
                target = bound[head] + chain[len(head):]
                if node_of(target) != src:
                    private.append(f"{where(n)}: {chain}.{n.attr} (private to {node_of(target)})")
            elif head not in ("self", "cls") and defined.get(n.attr) and src not in defined[n.attr]:
                owners = ", ".join(sorted(defined[n.attr]))
                private.append(f"{where(n)}: {ast.unparse(n)} reads {n.attr}, private to {owners}; "
                               f"use (or add) a public accessor")
    edges = {a: {b: w for b, w in bs.items() if b != a} for a, bs in edges.items()}
    return edges, sorted(set(private))


def _dynamic_import(call):
    """Whether a call is ``importlib.import_module(...)`` or ``__import__(...)`` (an import by name)."""
    f = call.func
    return (isinstance(f, ast.Attribute) and f.attr == "import_module") or \
        (isinstance(f, ast.Name) and f.id in ("import_module", "__import__"))


def inner_imports(roots):
    """["file:line: import ..."] of every import inside a function (any depth: a method, a nested
    function or a block of one) that is not an OPTIONAL dependency (a relative import never is), an
    import by name (``importlib.import_module``) included: only a literal optional name passes."""
    bad = {}
    for path, _ in modules(roots).values():
        tree = ast.parse(path.read_text(), filename=str(path))
        for fn in ast.walk(tree):
            if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                continue
            for n in ast.walk(fn):
                if isinstance(n, ast.Import):
                    tops = {a.name.split(".")[0] for a in n.names}
                elif isinstance(n, ast.ImportFrom):
                    tops = {"." * n.level} if n.level else {n.module.split(".")[0]}
                elif isinstance(n, ast.Call) and _dynamic_import(n):
                    arg = n.args[0] if n.args else None
                    literal = isinstance(arg, ast.Constant) and isinstance(arg.value, str)
                    tops = {arg.value.split(".")[0] if literal and not arg.value.startswith(".") else "?"}
                else:
                    continue
                if not tops <= OPTIONAL:
                    rel = path.relative_to(CHECKOUT) if CHECKOUT in path.parents else path
                    bad[(str(rel), n.lineno)] = f"{rel}:{n.lineno}: {ast.unparse(n)}"
    return [bad[k] for k in sorted(bad)]


def module_edges(roots):
    """{module: {module it imports: [where]}} over the package's own modules (``from . import x``
    is an edge to module ``x``, ``from .x import y`` to ``x``, ``from .. import y`` to the package
    when y is not a module of it), at any level of the file."""
    mods = modules(roots)
    edges = {}
    for m, (path, is_package) in mods.items():
        out = defaultdict(list)
        for n in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(n, ast.Import):
                targets = [a.name for a in n.names if a.name.split(".")[0] == "urvm_mj"]
            elif isinstance(n, ast.ImportFrom):
                base = _from_base(m, is_package, n)
                if not base or base.split(".")[0] != "urvm_mj":
                    continue
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base for a in n.names]
            else:
                continue
            for t in targets:
                while t not in mods and "." in t:
                    t = t.rsplit(".", 1)[0]
                if t in mods and t != m:
                    rel = path.relative_to(CHECKOUT) if CHECKOUT in path.parents else path
                    out[t].append((f"{rel}:{n.lineno}", m))
        edges[m] = dict(out)
    return edges


def cycles(edges):
    """Strongly connected components with more than one node (Tarjan), each as a sorted list."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in edges.get(v, {}):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def describe_cycle(edges, comp):
    """One closed path through a cycle's nodes, each step with the import that makes it."""
    comp = set(comp)
    start = min(comp)
    path, seen = [start], {start}
    while True:   # walk inside the component until a node repeats
        nxt = sorted(w for w in edges[path[-1]] if w in comp)
        back = [w for w in nxt if w in seen]
        step = back[0] if back else nxt[0]
        path.append(step)
        if step in seen:
            break
        seen.add(step)
    path = path[path.index(path[-1]):]
    return "\n".join(f"  {a} -> {b}  ({edges[a][b][0][0]})" for a, b in zip(path, path[1:]))


def door_violations(edges):
    bad = []
    for src, dsts in sorted(edges.items()):
        if src not in DOORS:
            first = min(w for sites in dsts.values() for w, _ in sites) if dsts else "no imports"
            bad.append(f"node {src!r} ({first}) is not in the door table of tests/test_architecture.py: "
                       f"decide what it may import and add it")
            continue
        for dst, sites in sorted(dsts.items()):
            sites = sorted(set(sites))   # one line per import statement
            if DOORS[src] is not ANY and dst not in DOORS[src]:
                bad += [f"{w}: {src} -> {dst} is not a door (allowed: {sorted(DOORS[src])})"
                        for w, _ in sites]
            allowed_modules = ONLY_FROM.get((src, dst))
            if allowed_modules is not None:
                bad += [f"{w}: {src} -> {dst} only from {sorted(allowed_modules)}" for w, m in sites
                        if m not in allowed_modules]
    return bad


# -- the tree --------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def tree():
    return analyse(ROOTS)


def test_the_walk_sees_the_packages(tree):
    edges, _ = tree
    nodes = set(edges) | {d for ds in edges.values() for d in ds}
    assert {"plant", "model", "control", "experiments", "env", "viz", "hydro", "thrusters"} <= nodes
    assert "plant" in edges["experiments"] and "records" in edges["viz"]


def test_no_import_cycle_between_packages(tree):
    edges, _ = tree
    found = cycles(edges)
    assert not found, "import cycles:\n" + "\n\n".join(describe_cycle(edges, c) for c in found)


def test_every_import_goes_through_a_door(tree):
    edges, _ = tree
    bad = door_violations(edges)
    assert not bad, "imports outside the door table:\n  " + "\n  ".join(bad)


def test_no_private_name_of_another_package(tree):
    _, private = tree
    assert not private, "private names used across packages:\n  " + "\n  ".join(private)


def test_no_import_cycle_between_modules():
    edges = module_edges(ROOTS)
    found = cycles(edges)
    assert not found, "import cycles between modules:\n" + "\n\n".join(describe_cycle(edges, c)
                                                                       for c in found)


def test_no_import_inside_a_function_but_an_optional_dependency():
    bad = inner_imports(ROOTS)
    assert not bad, ("imports inside functions (move them to the top of the module; only the optional "
                     f"dependencies {sorted(OPTIONAL)} may wait for a call):\n  " + "\n  ".join(bad))


# -- the checker catches what it should ------------------------------------------------------------
def _write(root, files):
    for rel, text in files.items():
        p = root / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
    return {"urvm_mj": root / "urvm_mj"}


def test_checker_reports_an_injected_cycle_door_and_private_reads(tmp_path):
    roots = _write(tmp_path, {
        "urvm_mj/__init__.py": "",
        "urvm_mj/plant/__init__.py": "from .plant import Plant\n",
        "urvm_mj/plant/plant.py": ("from ..viz import show\n\nclass Plant:\n"
                                   "    def __init__(self):\n        self._q_adr = [0]\n"),
        "urvm_mj/viz/__init__.py": "def show():\n    from ..plant.plant import _helper\n",
        "urvm_mj/env/__init__.py": ("import urvm_mj.plant.plant as pp\n\n"
                                    "def f(p):\n    return p._q_adr, pp._CACHE\n"),
    })
    edges, private = analyse(roots)
    assert cycles(edges) == [["plant", "viz"]]
    text = describe_cycle(edges, ["plant", "viz"])
    assert "plant -> viz" in text and "viz -> plant" in text and "plant.py:1" in text
    assert any("plant -> viz is not a door" in b for b in door_violations(edges))
    assert any("from urvm_mj.plant.plant import _helper (private to plant)" in v for v in private)
    assert any("p._q_adr reads _q_adr, private to plant" in v for v in private)
    assert any("pp._CACHE (private to plant)" in v for v in private)


def test_checker_accepts_doors_and_own_private_names(tmp_path):
    roots = _write(tmp_path, {
        "urvm_mj/__init__.py": "from .plant import Plant\n",
        "urvm_mj/plant/__init__.py": "from ._impl import Plant\n",
        "urvm_mj/plant/_impl.py": "class Plant:\n    def __init__(self):\n        self._x = 1\n",
        "urvm_mj/viz/__init__.py": "from ..plant import Plant\n\ndef f(p):\n    return p.x\n",
    })
    edges, private = analyse(roots)
    assert cycles(edges) == [] and door_violations(edges) == [] and private == []
    assert set(edges["viz"]) == {"plant"}


def test_checker_reports_a_node_missing_from_the_door_table(tmp_path):
    roots = _write(tmp_path, {"urvm_mj/__init__.py": "", "urvm_mj/plant/__init__.py": "",
                              "urvm_mj/mystery/__init__.py": "from .. import plant\n"})
    edges, _ = analyse(roots)
    assert any("node 'mystery'" in b for b in door_violations(edges))


def test_checker_reports_an_import_inside_a_function_and_accepts_optional_ones(tmp_path):
    roots = _write(tmp_path, {
        "urvm_mj/__init__.py": "import numpy\n",
        "urvm_mj/plant/__init__.py": ("def f():\n    import numpy\n\n"
                                      "class P:\n    def g(self):\n        if True:\n"
                                      "            from ..hydro import drag\n"
                                      "        def h():\n            from os import path\n"),
        "urvm_mj/viz/__init__.py": ("import importlib\n\ndef show(name):\n"
                                    "    import matplotlib.pyplot as plt\n"
                                    "    from scipy.optimize import brentq\n    import rerun as rr\n"
                                    "    importlib.import_module('ray')\n"
                                    "    return importlib.import_module(name)\n"),
    })
    bad = inner_imports(roots)
    assert len(bad) == 4, bad
    assert bad[0].endswith("urvm_mj/plant/__init__.py:2: import numpy")
    assert bad[1].endswith("urvm_mj/plant/__init__.py:7: from ..hydro import drag")
    assert bad[2].endswith("urvm_mj/plant/__init__.py:9: from os import path")
    assert bad[3].endswith("urvm_mj/viz/__init__.py:8: importlib.import_module(name)")


def test_checker_reports_a_cycle_between_two_modules_of_one_package(tmp_path):
    roots = _write(tmp_path, {
        "urvm_mj/__init__.py": "",
        "urvm_mj/control/__init__.py": "from .keeper import Keeper\n",
        "urvm_mj/control/keeper.py": "from .compiled import Compiled\n\nclass Keeper:\n    pass\n",
        "urvm_mj/control/compiled.py": "from . import keeper\n\nclass Compiled:\n    pass\n",
    })
    edges = module_edges(roots)
    assert cycles(edges) == [["urvm_mj.control.compiled", "urvm_mj.control.keeper"]]
    text = describe_cycle(edges, cycles(edges)[0])
    assert "compiled.py:1" in text and "keeper.py:1" in text
    assert cycles(analyse(roots)[0]) == []      # one node: the package-level check cannot see it
