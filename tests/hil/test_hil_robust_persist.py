"""Nothing lost: parameter and mission files survive SIGKILL mid-save (always the old or the new)."""

import os
import random
import signal
import time

from autopilot.app import all_param_defs
from autopilot.mission.store import read_wpl
from autopilot.params import ParamRegistry, read_param_file


def _saver(kind: str, path) -> None:
    """The child: save as fast as it can, alternating between two contents, until killed."""
    from autopilot.mission.items import MissionItem
    from autopilot.mission.store import write_wpl
    from autopilot.params import ParamStore

    reg = ParamRegistry(all_param_defs())
    store = ParamStore(path)

    def wp(n):
        return [MissionItem(seq=i, frame=3, command=16, current=int(i == 0), autocontinue=1, param2=2.0,
                            x=63.44 + i * 1e-4, y=10.4, z=-5.0) for i in range(n)]

    missions = (wp(3), wp(40))
    k = 0
    while True:
        k += 1
        if kind == "param":
            reg.set("DEP_KP", 100.0 + (k % 2))      # both values from the same save:
            reg.set("DH_DEPTH_M", 7.0 + (k % 2))    # the file holds (100, 7) or (101, 8)
            store.save(reg)
        else:
            write_wpl(path, missions[k % 2])


def _kill_loop(kind: str, path, rounds: int, seed: int):
    # fork, not a new interpreter: the child starts saving at once (no imports), so each
    # kill lands at a random point of the save loop within a few milliseconds.
    rng = random.Random(seed)
    seen = []
    for _ in range(rounds):
        pid = os.fork()
        if pid == 0:
            try:
                _saver(kind, path)
            finally:
                os._exit(1)
        time.sleep(rng.uniform(0.005, 0.05))
        os.kill(pid, signal.SIGKILL)
        _, status = os.waitpid(pid, 0)
        assert os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL
        if path.exists():
            seen.append(check(kind, path))
    return seen


def check(kind, path):
    if kind == "param":
        values = read_param_file(ParamRegistry(all_param_defs()), path, unknown_ok=False).applied
        pair = (values["DEP_KP"], values["DH_DEPTH_M"])
        assert pair in ((100.0, 7.0), (101.0, 8.0)), pair   # one whole save, never a mix or a torn file
        return pair
    items = read_wpl(path)
    assert len(items) in (3, 40) and [i.seq for i in items] == list(range(len(items)))
    return len(items)


def test_param_file_is_old_or_new_under_sigkill(tmp_path):
    path = tmp_path / "params.param"
    seen = _kill_loop("param", path, rounds=40, seed=1)
    assert len(set(seen)) == 2                         # both contents were caught: the kills landed mid-loop
    leftovers = [p.name for p in tmp_path.iterdir() if p.name != "params.param"]
    assert all(name.startswith(".params.param.tmp") for name in leftovers)   # at most dead temp files


def test_mission_file_is_old_or_new_under_sigkill(tmp_path):
    path = tmp_path / "mission.waypoints"
    seen = _kill_loop("mission", path, rounds=40, seed=2)
    assert len(set(seen)) == 2
