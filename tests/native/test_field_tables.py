"""The C parser's tables (src/urvm_parse.c) against the Python schema, field by field: one set of
annotation names and one Healey parameter order, whichever parser reads a file."""
import pytest
from native_helpers import requires_native

import urvm_mj.native as native
from urvm_mj.native import tables
from urvm_mj.plant.annotations import parse
from urvm_mj.plant.model_io import load_spec
from urvm_mj.thrusters import HealeyParams

pytestmark = requires_native


def _schema():
    """(numeric fields, text fields) of the Python reader, wherever the schema lives now."""
    try:
        from urvm_mj.model import mjcf_read as schema
    except ImportError:
        from urvm_mj.plant import annotations as schema
    numeric = getattr(schema, "NUMERIC_FIELDS", None)
    text = getattr(schema, "TEXT_FIELDS", None)
    if numeric is None:   # the older schema: one set of numerics, drag_geom the one text field
        numeric, text = tuple(sorted(schema.BODY_FIELDS)), ("drag_geom",)
    return tuple(numeric), tuple(text)


def test_body_numeric_fields_are_the_python_ones():
    numeric, _ = _schema()
    c = tables.body_numeric_fields()
    assert len(c) == len(set(c)), f"C table repeats a field: {c}"
    assert sorted(c) == sorted(numeric), (f"C-only: {sorted(set(c) - set(numeric))}, "
                                          f"Python-only: {sorted(set(numeric) - set(c))}")


def test_body_text_fields_are_the_python_ones():
    _, text = _schema()
    assert sorted(tables.body_text_fields()) == sorted(text)


def test_healey_order_is_HealeyParams_ORDER_position_by_position():
    c = tables.healey_order()
    assert len(c) == len(HealeyParams.ORDER)
    for i, (a, b) in enumerate(zip(c, HealeyParams.ORDER)):
        assert a == b, f"Healey parameter {i}: C reads {a!r}, Python {b!r}"


def test_plugin_attributes_are_the_python_flags_and_the_quadrature():
    assert tables.attributes() == (*native.FLAGS, "gauss_points")


@pytest.mark.parametrize("kind", ["numeric", "text"])
def test_both_parsers_refuse_a_field_of_the_other_kind(kind):
    """drag_geom as a <numeric>, or a numeric field as a <text>: both parsers refuse it by name."""
    spec, _ = load_spec(None)
    if kind == "numeric":
        spec.add_numeric(name="urvm:vehicle:drag_geom", data=[1.0])
    else:
        spec.add_text(name="urvm:vehicle:displaced_mass", data="32")
    m = spec.compile()
    other = "text" if kind == "numeric" else "numeric"
    with pytest.raises(ValueError, match=f"urvm:vehicle:.*must be a <{other}> element"):
        native.check(m)
    with pytest.raises(ValueError, match=f"urvm:vehicle:.*must be a <{other}> element"):
        parse(m, "test")
