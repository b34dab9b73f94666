"""Shared helpers of the study tests: a quick variant of a shipped study and bitwise table equality."""
from dataclasses import replace

import numpy as np

from urvm_mj.studies import STUDIES, read_table


def quick(name="coupling", duration=1.0, **kw):
    """A shipped study with 1 s runs (the thesis pulse and the divergences at long control periods
    still happen within the first second)."""
    return replace(STUDIES[name], duration=duration, **kw)


def cells(folder):
    """{column: bytes or list} of a study folder's table without wall_s: floats as their bits (NaN
    included), so that == is bit-for-bit equality."""
    t = read_table(folder)
    out = {}
    for name in t.column_names:
        if name == "wall_s":
            continue
        col = t.column(name).to_pylist()
        out[name] = np.array(col, dtype=float).tobytes() if t.schema.field(name).type == "double" else col
    return out


def assert_same_table(a, b):
    ca, cb = cells(a), cells(b)
    assert list(ca) == list(cb)
    for k in ca:
        assert ca[k] == cb[k], f"column {k} differs"
