"""ParamStore's background saves: the loop hands the text over and goes on; the file follows."""

import time

import autopilot.params as params_module
from autopilot.params import ParamDef, ParamRegistry, ParamStore, read_param_file


def test_a_slow_disk_does_not_stop_tick_and_the_latest_values_land(tmp_path, monkeypatch):
    real_write = params_module.atomic_write_text

    def slow_write(path, text):              # a busy disk: fsync taking 0.3 s
        time.sleep(0.3)
        real_write(path, text)

    monkeypatch.setattr(params_module, "atomic_write_text", slow_write)
    reg = ParamRegistry([ParamDef("TST_GAIN", 1.0, 0.0, 100.0, "", "g")])
    store = ParamStore(tmp_path / "u.param", save_delay_s=0.1, background=True)
    store.attach(reg)
    worst_tick_s = 0.0
    t0 = time.monotonic()
    for i in range(60):                      # a change every 10 ms for 0.6 s, ticks at 100 Hz
        reg.set("TST_GAIN", 2.0 + i)
        t = time.monotonic()
        store.tick(t - t0)
        worst_tick_s = max(worst_tick_s, time.monotonic() - t)
        time.sleep(0.01)
    assert worst_tick_s < 0.05               # never waited for the disk
    store.tick(10.0)
    store.tick(10.2)                         # the last change handed over
    store.flush()
    assert read_param_file(reg, store.path).applied == {"TST_GAIN": 61.0}
    assert store._writer.written < 10        # newer texts replaced ones not yet written


def test_a_synchronous_save_waits_for_the_background_one(tmp_path, monkeypatch):
    real_write = params_module.atomic_write_text
    monkeypatch.setattr(params_module, "atomic_write_text", lambda p, t: (time.sleep(0.2), real_write(p, t)))
    reg = ParamRegistry([ParamDef("TST_GAIN", 1.0, 0.0, 100.0, "", "g")])
    store = ParamStore(tmp_path / "u.param", save_delay_s=0.0, background=True)
    store.attach(reg)
    reg.set("TST_GAIN", 5.0)
    store.tick(0.0)
    store.tick(0.0)                          # 5.0 handed to the writer, not yet on disk
    reg.set("TST_GAIN", 7.0)
    store.save(reg)                          # must not be overwritten by the older background write
    time.sleep(0.3)
    assert read_param_file(reg, store.path).applied == {"TST_GAIN": 7.0}
