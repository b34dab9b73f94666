"""The C library's units, read statically from ``urvm_mj/native/src`` (no compiler needed).

A unit is ``name.c`` with its header ``name.h`` (or a header alone, e.g. the static inline math). The
suite fails on

  (a) a function (static or not) or a typedef defined in two units: a law or a helper written twice,
  (b) a prototype written by hand in a ``.c`` file for a function another unit defines (it must come
      from that unit's header), or a call into another unit whose header the caller does not include,
  (c) a circle between units, in the includes or in the calls.

Each failure names the file and the function, so the fix is where the message points.
"""
import re
from collections import defaultdict
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "urvm_mj" / "native" / "src"
KEYWORDS = {"if", "for", "while", "switch", "return", "sizeof", "do", "else", "case", "defined",
            "_Static_assert", "static_assert", "offsetof", "__attribute__", "alignof", "_Alignof"}


def _strip(text):
    """The source without comments, string/char literals and preprocessor lines (includes kept apart)."""
    text = re.sub(r"/\*.*?\*/", lambda m: "\n" * m.group().count("\n"), text, flags=re.S)
    text = re.sub(r"//[^\n]*", "", text)
    text = re.sub(r'"(\\.|[^"\\\n])*"', '""', text)
    text = re.sub(r"'(\\.|[^'\\\n])*'", "''", text)
    lines, joined = [], text.replace("\\\n", " ")
    for line in joined.split("\n"):
        lines.append("" if line.lstrip().startswith("#") else line)
    return "\n".join(lines)


def includes(path):
    return re.findall(r'^\s*#\s*include\s+"([^"]+)"', path.read_text(), flags=re.M)


def top_level(text):
    """[(kind, name, body, head)] of the file-scope functions ('def' with body, 'decl' without) and
    typedefs; head: the text before the name (storage class, attributes, return type)."""
    out, depth, i, n = [], 0, 0, len(text)
    start = 0   # where the current file-scope statement began
    while i < n:
        c = text[i]
        if c == "{":
            if depth == 0:
                head = text[start:i]
                m = re.search(r"\b([A-Za-z_]\w*)\s*\(([^()]|\([^()]*\))*\)\s*$", head)
                body_start = i
            depth += 1
        elif c == "}":
            depth -= 1
            if depth == 0:
                if m and m.group(1) not in KEYWORDS and not re.search(r"\b(struct|enum|union)\b[^(]*$",
                                                                       head[:m.start()]):
                    out.append(("def", m.group(1), text[body_start:i + 1], head[:m.start()]))
                elif head.strip().startswith("typedef") or "typedef" in head:
                    rest = text[i + 1:text.find(";", i)]
                    name = re.findall(r"[A-Za-z_]\w*", rest)
                    if name:
                        out.append(("typedef", name[-1], "", ""))
                start, m = i + 1, None
        elif c == ";" and depth == 0:
            stmt = text[start:i].strip()
            if stmt.startswith("typedef"):
                fn = re.search(r"\(\s*\*\s*([A-Za-z_]\w*)\s*\)", stmt)
                names = [fn.group(1)] if fn else re.findall(r"[A-Za-z_]\w*", stmt)[-1:]
                out += [("typedef", nm, "", "") for nm in names]
            else:
                d = re.search(r"\b([A-Za-z_]\w*)\s*\(([^()]|\([^()]*\))*\)\s*$", stmt)
                if d and d.group(1) not in KEYWORDS and "=" not in stmt[:d.start()]:
                    out.append(("decl", d.group(1), "", stmt[:d.start()]))
            start = i + 1
        i += 1
    return out


def units(src=SRC):
    """{unit: {"files": [...], "defs": {name: file}, "decls": {name: file}, "types": {...},
    "calls": {name}, "includes": {unit}}} of every .c/.h under src."""
    table = defaultdict(lambda: {"files": [], "defs": {}, "decls": {}, "types": {}, "calls": set(),
                                 "includes": set()})
    for path in sorted(list(src.glob("*.c")) + list(src.glob("*.h"))):
        u = table[path.stem]
        u["files"].append(path.name)
        u["includes"] |= {Path(h).stem for h in includes(path) if (src / h).exists()} - {path.stem}
        for kind, name, body, _ in top_level(_strip(path.read_text())):
            if kind == "def":
                u["defs"].setdefault(name, []).append(path.name)
                u["calls"] |= set(re.findall(r"\b([A-Za-z_]\w*)\s*\(", body)) - KEYWORDS
            elif kind == "decl":
                u["decls"].setdefault(name, []).append(path.name)
            else:
                u["types"].setdefault(name, []).append(path.name)
    return dict(table)


def _closure(graph, start):
    seen, todo = set(), [start]
    while todo:
        for nxt in graph.get(todo.pop(), ()):
            if nxt not in seen:
                seen.add(nxt)
                todo.append(nxt)
    return seen


def cycles(graph):
    """The edges (a, b) that lie on a circle of the directed graph."""
    return sorted((a, b) for a in graph for b in graph[a] if a != b and a in _closure(graph, b))


def problems(src=SRC):
    us = units(src)
    owner = {}
    out = []
    for kind in ("defs", "types"):
        where = defaultdict(list)
        for u, info in us.items():
            for name, files in info[kind].items():
                where[name].append(f"{files[0]}")
                if kind == "defs":
                    owner.setdefault(name, u)
        out += [f"{'function' if kind == 'defs' else 'typedef'} {name} defined in {len(fs)} units: "
                f"{', '.join(fs)}" for name, fs in sorted(where.items()) if len(fs) > 1]
    for u, info in sorted(us.items()):
        for name, files in sorted(info["decls"].items()):
            for f in files:
                if f.endswith(".c") and owner.get(name, u) != u:
                    out.append(f"{f}: prototype of {name} written by hand (include {owner[name]}.h)")
    calls = {u: {owner[c] for c in info["calls"] if c in owner and c not in info["defs"] and owner[c] != u}
             for u, info in us.items()}
    incl = {u: info["includes"] for u, info in us.items()}
    for u in sorted(us):
        reach = _closure(incl, u)
        for v in sorted(calls[u]):
            if v not in reach:
                names = sorted(c for c in us[u]["calls"] if owner.get(c) == v and c not in us[u]["defs"])
                out.append(f"{'/'.join(us[u]['files'])}: calls {', '.join(names)} of unit {v} without "
                           f"including its header")
    out += [f"include circle through {a} -> {b}" for a, b in cycles(incl)]
    out += [f"call circle through {a} -> {b}" for a, b in cycles(calls)]
    return out


def api_problems(src=SRC, umbrella="urvm.h"):
    """Functions the library exports (defined in a .c, not static, not declared URVM_HIDDEN) that no
    header reachable from ``umbrella`` declares, and hidden or static functions it declares."""
    public, hidden, exported = set(), set(), {}
    # macros that expand to a storage class (URVM_ALWAYS_INLINE: static inline ...), and MuJoCo's
    # mjPLUGIN_LIB_INIT, which defines a static constructor
    static = {"static", "mjPLUGIN_LIB_INIT"} | {
        m for h in src.glob("*.h") for m in re.findall(r"^\s*#\s*define\s+(\w+)\s+[^\n]*\bstatic\b",
                                                     h.read_text(), flags=re.M)}

    def is_static(head, name=""):
        return bool(static & {*head.split(), name})

    seen, todo = set(), [umbrella]
    while todo:
        h = todo.pop()
        if h in seen or not (src / h).exists():
            continue
        seen.add(h)
        todo += includes(src / h)
        for kind, name, _, head in top_level(_strip((src / h).read_text())):
            if kind in ("decl", "def"):
                (hidden if "URVM_HIDDEN" in head or is_static(head, name) else public).add(name)
    for path in sorted(src.glob("*.h")):
        for kind, name, _, head in top_level(_strip(path.read_text())):
            if kind == "decl" and "URVM_HIDDEN" in head:
                hidden.add(name)
    for path in sorted(src.glob("*.c")):
        for kind, name, _, head in top_level(_strip(path.read_text())):
            if kind == "def" and not is_static(head, name) and name not in hidden:
                exported[name] = path.name
    out = [f"{f}: {name} is exported but {umbrella} does not declare it (declare it in its unit's "
           f"header, or mark it URVM_HIDDEN)" for name, f in sorted(exported.items())
           if name not in public]
    return out + [f"{umbrella} declares {name}, which is hidden or static"
                  for name in sorted(public & hidden)]


def test_the_public_header_declares_exactly_what_the_library_exports():
    found = api_problems()
    assert not found, "C API:\n  " + "\n  ".join(found)


def test_every_function_and_type_has_one_home_and_no_unit_circle():
    found = problems()
    assert not found, "C units:\n  " + "\n  ".join(found)


# -- the checker bites ------------------------------------------------------------------------------
def _write(tmp_path, files):
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    return problems(tmp_path)


def test_the_checker_accepts_a_clean_pair_of_units(tmp_path):
    assert _write(tmp_path, {
        "a.h": "#ifndef A\n#define A\nint a_f(int x);\n"
               "static inline int sq(int x) { return x * x; }\n#endif\n",
        "a.c": '#include "a.h"\nint a_f(int x) { return sq(x); }\n',
        "b.c": '#include "a.h"\nstatic int b_g(int y) { return a_f(y) + sq(y); }\n'
               "typedef int (*b_fn)(int);\n",
    }) == []


@pytest.mark.parametrize("files, expected", [
    ({"a.c": "static int twice(int x) { return 2 * x; }\n",
      "b.c": "static int twice(int y) { return y + y; }\n"}, "function twice defined in 2 units"),
    ({"a.c": "typedef void (*pool_fn)(void*, int);\n",
      "b.c": "typedef void (*pool_fn)(void*, int);\n"}, "typedef pool_fn defined in 2 units"),
    ({"a.h": "int a_f(int x);\n", "a.c": '#include "a.h"\nint a_f(int x) { return x; }\n',
      "b.c": "int a_f(int x);\nint b_g(int y) { return a_f(y); }\n"}, "prototype of a_f written by hand"),
    ({"a.h": "int a_f(int x);\n", "a.c": '#include "a.h"\nint a_f(int x) { return x; }\n',
      "b.c": "int b_g(int y) { return a_f(y); }\n"}, "without including its header"),
    ({"a.h": '#include "b.h"\n', "a.c": '#include "a.h"\n', "b.h": '#include "a.h"\n'}, "include circle"),
    ({"a.h": "int a_f(int);\n", "b.h": "int b_g(int);\n",
      "a.c": '#include "a.h"\n#include "b.h"\nint a_f(int x) { return b_g(x); }\n',
      "b.c": '#include "b.h"\n#include "a.h"\nint b_g(int x) { return x ? a_f(x - 1) : 0; }\n'},
     "call circle"),
])
def test_the_checker_rejects(tmp_path, files, expected):
    found = _write(tmp_path, files)
    assert any(expected in p for p in found), found


def test_the_api_checker_finds_an_undeclared_export_and_accepts_a_hidden_one(tmp_path):
    (tmp_path / "api.h").write_text('#include "a.h"\n')
    (tmp_path / "a.h").write_text("int a_f(int x);\nURVM_HIDDEN int a_g(int x);\n")
    (tmp_path / "a.c").write_text('#include "a.h"\nint a_f(int x) { return x; }\n'
                                  "int a_g(int x) { return x; }\n"
                                  "static int a_s(int x) { return x; }\nint a_e(int x) { return x; }\n")
    assert api_problems(tmp_path, "api.h") == [
        "a.c: a_e is exported but api.h does not declare it (declare it in its unit's header, or mark it "
        "URVM_HIDDEN)"]
