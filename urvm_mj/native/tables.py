"""The C parser's own tables (``src/urvm_parse.c``), read from the built library: the per-body
annotation fields (``<numeric>`` and ``<text>``), the Healey parameter order and the plugin's
configuration attributes. The C side keeps its own parser; tests/native/test_field_tables.py
checks these tables field by field against the Python schema."""
import ctypes

from . import load


def _strings(name):
    fn = getattr(load(), name)
    fn.restype = ctypes.c_char_p
    fn.argtypes = (ctypes.c_int,)
    out = []
    while (s := fn(len(out))) is not None:
        out.append(s.decode())
    return tuple(out)


def body_numeric_fields():
    """The ``urvm:<body>:<field>`` names the C parser accepts as ``<numeric>``, in its order."""
    return _strings("urvm_body_field")


def body_text_fields():
    """The ``urvm:<body>:<field>`` names the C parser accepts as ``<text>``."""
    return _strings("urvm_body_text_field")


def healey_order():
    """The order of the Healey parameters in ``urvm:thruster`` as the C parser reads them."""
    return _strings("urvm_healey_name")


def attributes():
    """The plugin's configuration attributes (``<plugin><config key=...>``)."""
    return _strings("urvm_attribute")
