"""The layouts of the records the C library shares with Python, read from the library itself.

Each record Python reads or writes (the packed model, the controller buffer and state, ``UrvmLoop``,
``StationObs``, the observation row, ...) has a table next to its definition in C
(``urvm_mj/native/src/urvm_layout.h``): its fields' names, offsets, sizes and types. This module builds
from those tables what Python needs, so no order is written twice:

- ``structure(record)``: a ``ctypes.Structure`` class of a C struct (fields in offset order, padding
  where the C compiler put some, its size checked against ``sizeof``);
- ``slices(record, n, h, d)``: ``{field: slice}`` into a row of doubles for a plant with ``n`` joints and
  ``h`` thrusters (``d``: a third dimension the record's table names, e.g. the sliding-mode DOFs of
  "ctl_diag"; a field running to the end of the record is ``slice(offset, None)``);
- ``size(record, n, h, d)``: the record's size (bytes for a struct, doubles for a row).

tests/native/test_layouts.py checks that the tables cover their records and that swapping two fields
in C changes nothing in Python's results.
"""
import ctypes
import functools
from typing import NamedTuple

from . import NativeUnavailable, load

DOUBLE, INT, INT64, PTR = 1, 2, 3, 4          # URVM_LT_* of urvm_layout.h
BYTES, DOUBLES = 1, 8                         # URVM_LU_*
CTYPES = {DOUBLE: ctypes.c_double, INT: ctypes.c_int, INT64: ctypes.c_longlong, PTR: ctypes.c_void_p}


class Field(NamedTuple):
    """One field of a record: offset and count in the record's unit (bytes or doubles); count -1:
    to the end of the record."""
    name: str
    offset: int
    count: int
    type: int


@functools.cache
def _lib():
    lib = load()
    if not hasattr(lib, "urvm_layout_field"):
        raise NativeUnavailable("the native library has no layout tables (urvm_layout_field): rebuild "
                                "urvm-mj (pip install --force-reinstall --no-deps --no-build-isolation .)")
    lib.urvm_layout_record.restype = ctypes.c_char_p
    lib.urvm_layout_record.argtypes = (ctypes.c_int,)
    lib.urvm_layout_size.restype = ctypes.c_int
    lib.urvm_layout_size.argtypes = (ctypes.c_char_p, ctypes.c_int, ctypes.c_int, ctypes.c_int,
                                     ctypes.POINTER(ctypes.c_int))
    lib.urvm_layout_field.restype = ctypes.c_int
    lib.urvm_layout_field.argtypes = (ctypes.c_char_p, ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_int,
                                      ctypes.POINTER(ctypes.c_char_p), *(ctypes.POINTER(ctypes.c_int),) * 3)
    return lib


def records():
    """The names of the records whose tables this build of the library holds."""
    lib, out = _lib(), []
    while (name := lib.urvm_layout_record(len(out))) is not None:
        out.append(name.decode())
    return tuple(out)


def _size_unit(record, n, h, d):
    unit = ctypes.c_int()
    sz = _lib().urvm_layout_size(record.encode(), int(n), int(h), int(d), ctypes.byref(unit))
    if sz < 0:
        raise KeyError(f"the native library has no layout table for record {record!r} "
                       f"(it has {', '.join(records())})")
    return sz, unit.value


def size(record, n=0, h=0, d=0):
    """The size of ``record`` for n joints, h thrusters (and d): bytes for a struct, doubles for a row."""
    return _size_unit(record, n, h, d)[0]


def unit(record):
    """``BYTES`` for a C struct, ``DOUBLES`` for a row of doubles."""
    return _size_unit(record, 0, 0, 0)[1]


@functools.cache
def fields(record, n=0, h=0, d=0):
    """The record's fields for n joints, h thrusters (and d), in offset order."""
    _size_unit(record, n, h, d)
    lib, out = _lib(), []
    name, off, cnt, typ = ctypes.c_char_p(), ctypes.c_int(), ctypes.c_int(), ctypes.c_int()
    outs = [ctypes.byref(x) for x in (name, off, cnt, typ)]
    while lib.urvm_layout_field(record.encode(), len(out), int(n), int(h), int(d), *outs) == 0:
        out.append(Field(name.value.decode(), off.value, cnt.value, typ.value))
    return tuple(sorted(out, key=lambda f: f.offset))


@functools.cache
def slices(record, n=0, h=0, d=0):
    """``{field: slice}`` of a row of doubles for n joints, h thrusters (and d)."""
    if unit(record) != DOUBLES:
        raise ValueError(f"record {record!r} is a C struct, not a row of doubles: use structure()")
    return {f.name: slice(f.offset, None if f.count < 0 else f.offset + f.count)
            for f in fields(record, n, h, d)}


@functools.cache
def structure(record):
    """A ``ctypes.Structure`` class laid out as the C struct ``record`` (pointers as ``c_void_p``)."""
    if unit(record) != BYTES:
        raise ValueError(f"record {record!r} is a row of doubles, not a C struct: use slices()")
    want = size(record)
    spec, at = [], 0
    for f in fields(record):
        ct = CTYPES[f.type]
        k, rest = divmod(f.count, ctypes.sizeof(ct))
        if rest or k < 1 or f.offset < at:
            raise NativeUnavailable(f"layout table {record!r}: field {f.name!r} (offset {f.offset}, "
                                    f"{f.count} bytes) does not fit its type or overlaps the one before")
        if f.offset > at:
            spec.append((f"_pad_{at}", ctypes.c_ubyte * (f.offset - at)))
        spec.append((f.name, ct if k == 1 else ct * k))
        at = f.offset + f.count
    doc = f"The C record {record!r}, laid out by its layout table (urvm_mj.native.layouts)."
    cls = type(record, (ctypes.Structure,), {"_fields_": spec, "__doc__": doc})
    if ctypes.sizeof(cls) < want:
        spec.append((f"_pad_{at}", ctypes.c_ubyte * (want - at)))
        cls = type(record, (ctypes.Structure,), {"_fields_": spec, "__doc__": doc})
    bad = [f.name for f in fields(record) if getattr(cls, f.name).offset != f.offset]
    if bad or ctypes.sizeof(cls) != want:
        raise NativeUnavailable(f"layout table {record!r}: ctypes places {bad or 'the end'} elsewhere than C "
                                f"(sizeof {ctypes.sizeof(cls)} vs {want})")
    return cls
