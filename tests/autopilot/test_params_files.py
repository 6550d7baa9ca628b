"""Parameter registry refusals, YAML defaults, the user store and .param files."""

import math
import os

import pytest

from autopilot import params as P
from autopilot.params import ParamDef, ParamError, ParamRegistry, ParamStore


def make_registry():
    return ParamRegistry([
        ParamDef("TST_GAIN", 1.5, 0.0, 10.0, "1", "a gain"),
        ParamDef("TST_COUNT", 3, 0, 100, "", "a count", is_int=True),
        ParamDef("TST_DEPTH", 0.1, 0.0, 50.0, "m", "a depth"),
    ])


@pytest.mark.parametrize("name,value", [
    ("TST_GAIN", 11.0), ("TST_GAIN", -0.1), ("TST_GAIN", math.nan), ("TST_GAIN", math.inf),
    ("TST_GAIN", "abc"), ("TST_COUNT", 2.5), ("TST_COUNT", 101),
])
def test_refused_set_leaves_value(name, value):
    reg = make_registry()
    before = reg.snapshot()
    with pytest.raises(ParamError):
        reg.set(name, value)
    assert reg.snapshot() == before


def test_yaml_defaults_apply_and_changed_is_relative_to_them(tmp_path):
    reg = make_registry()
    f = tmp_path / "autopilot.yaml"
    f.write_text("# defaults\nTST_GAIN: 2.5\nTST_COUNT: 7\n")
    P.load_yaml_defaults(reg, f)
    assert reg["TST_GAIN"] == 2.5 and reg.default("TST_GAIN") == 2.5 and reg["TST_COUNT"] == 7
    assert reg.changed() == {}
    reg.set("TST_GAIN", 3.0)
    assert reg.changed() == {"TST_GAIN": 3.0}


@pytest.mark.parametrize("text,line,word", [
    ("TST_GAIN: 2\nNOPE_X: 1\n", 2, "unknown"),
    ("TST_GAIN: 2\n\nTST_COUNT: 2.5\n", 3, "integer"),
    ("TST_GAIN: 20\n", 1, "outside"),
    ("TST_GAIN: 1\nTST_DEPTH: deep\n", 2, "not a number"),
    ("TST_GAIN: 1\nTST_GAIN: 2\n", 2, "twice"),
    ("TST_GAIN: [1, 2]\n", 1, "number"),
    ("TST_GAIN: 1\n  bad: : :\n", 2, "YAML"),
])
def test_yaml_loader_names_bad_line_and_changes_nothing(tmp_path, text, line, word):
    reg = make_registry()
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    before = reg.snapshot()
    with pytest.raises(ParamError) as err:
        P.load_yaml_defaults(reg, f)
    assert f"{f}:{line}:" in str(err.value)
    assert word in str(err.value)
    assert reg.snapshot() == before


def test_user_store_saves_only_changes_and_reloads(tmp_path):
    path = tmp_path / "user.param"
    reg = make_registry()
    store = ParamStore(path)
    reg.set("TST_GAIN", 4.25)
    store.save(reg)
    text = path.read_text()
    assert "TST_GAIN" in text and "TST_COUNT" not in text
    fresh = make_registry()
    assert ParamStore(path).load(fresh) == {"TST_GAIN": 4.25}
    assert fresh["TST_GAIN"] == 4.25 and fresh["TST_COUNT"] == 3


def test_user_store_keeps_parameters_this_build_lacks(tmp_path):
    """A parameter a release renamed or removed (NAV_TOUT_S went) must not throw the user's other
    changes away: the known ones load, the unknown one is kept and written back on every save."""
    path = tmp_path / "user.param"
    path.write_text("TST_GAIN 2.5\nOLD_TIMEOUT 2\n")
    reg = make_registry()
    store = ParamStore(path)
    assert store.load(reg) == {"TST_GAIN": 2.5}
    assert reg["TST_GAIN"] == 2.5 and store.unknown == {"OLD_TIMEOUT": 2.0} and store.load_error is None
    reg.set("TST_COUNT", 7)
    assert store.save(reg) is None                        # not a corrupt file: nothing kept aside
    text = path.read_text()
    assert "OLD_TIMEOUT" in text and "TST_COUNT" in text and "TST_GAIN" in text
    assert [p.name for p in tmp_path.iterdir()] == ["user.param"]


def test_autosave_after_delay(tmp_path):
    path = tmp_path / "user.param"
    reg = make_registry()
    store = ParamStore(path, save_delay_s=0.5)
    store.attach(reg)
    reg.set("TST_COUNT", 9)
    store.tick(10.0)
    assert not path.exists()          # debounced
    store.tick(10.6)
    assert path.exists() and not store.dirty
    assert "TST_COUNT        9" in path.read_text()


def test_crash_after_temp_write_keeps_old_file(tmp_path, monkeypatch):
    path = tmp_path / "user.param"
    reg = make_registry()
    reg.set("TST_GAIN", 2.0)
    ParamStore(path).save(reg)
    old = path.read_text()
    reg.set("TST_GAIN", 3.0)

    def crash(*_a):
        raise OSError("power cut")
    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(OSError):
        ParamStore(path).save(reg)
    monkeypatch.undo()
    assert path.read_text() == old
    assert [p.name for p in tmp_path.iterdir()] == ["user.param"]   # temp file cleaned up
    fresh = make_registry()
    ParamStore(path).load(fresh)
    assert fresh["TST_GAIN"] == 2.0


def test_corrupt_user_file_named_and_kept_aside(tmp_path):
    path = tmp_path / "user.param"
    path.write_text("TST_GAIN 2\nTST_COUNT lots\n")
    reg = make_registry()
    store = ParamStore(path)
    with pytest.raises(ParamError) as err:
        store.load(reg)
    assert f"{path}:2:" in str(err.value)
    assert reg["TST_GAIN"] == 1.5                 # nothing applied
    reg.set("TST_DEPTH", 5.0)
    backup = store.save(reg)
    assert backup is not None and backup.read_text() == "TST_GAIN 2\nTST_COUNT lots\n"
    assert "TST_DEPTH" in path.read_text()


def test_param_file_round_trip_and_formats(tmp_path):
    reg = make_registry()
    reg.set("TST_GAIN", 0.1 + 0.2)                # a value that needs all digits
    reg.set("TST_COUNT", 42)
    f = tmp_path / "out.param"
    P.export_param_file(reg, f)
    other = make_registry()
    result = P.import_param_file(other, f)
    assert other.snapshot() == reg.snapshot()
    assert result.unknown == []
    g = tmp_path / "mixed.param"
    g.write_text("# MAVProxy\nTST_GAIN,2.5\nTST_COUNT 5  # five\nARMING_CHECK 1\n"
                 "1\t1\tTST_DEPTH\t7.5\t9\n")
    result = P.import_param_file(other, g)
    assert (other["TST_GAIN"], other["TST_COUNT"], other["TST_DEPTH"]) == (2.5, 5, 7.5)
    assert result.unknown == ["ARMING_CHECK"]


def test_param_file_bad_line_applies_nothing(tmp_path):
    reg = make_registry()
    g = tmp_path / "bad.param"
    g.write_text("TST_GAIN 2.5\nTST_COUNT 500\n")
    with pytest.raises(ParamError) as err:
        P.import_param_file(reg, g)
    assert f"{g}:2:" in str(err.value)
    assert reg["TST_GAIN"] == 1.5


def test_real32_helpers():
    assert P.from_real32(P.to_real32(0.1)) == 0.1
    assert P.same_on_wire(0.1, P.to_real32(0.1))
    assert not P.same_on_wire(0.1, 0.1001)
