"""Property tests: .param files and REAL32 decoding round-trip for any value."""


from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot import params as P
from autopilot.params import ParamDef, ParamRegistry

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)


@settings(max_examples=200, deadline=None)
@given(st.lists(finite, min_size=1, max_size=8))
def test_param_text_round_trip_is_exact(values):
    names = {f"PRP_V{i}": v for i, v in enumerate(values)}
    parsed = P.parse_param_text(P.format_param_text(names, "header"))
    assert {e.name: e.value for e in parsed} == names


@settings(max_examples=300, deadline=None)
@given(finite)
def test_from_real32_same_float32_and_idempotent(value):
    r32 = P.to_real32(value)
    short = P.from_real32(r32)
    assert P.to_real32(short) == r32
    assert P.from_real32(short) == short
    assert len(repr(short)) <= max(len(repr(r32)), 11)


@settings(max_examples=100, deadline=None)
@given(st.floats(min_value=0.0, max_value=50.0))
def test_changed_ignores_what_the_wire_cannot_tell_apart(value):
    reg = ParamRegistry([ParamDef("PRP_X", value, 0.0, 50.0)])
    reg.set("PRP_X", min(50.0, max(0.0, P.from_real32(P.to_real32(value)))))
    assert reg.changed() == {}
