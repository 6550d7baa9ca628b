"""`auv bench NAME [options]` (tools/bench/cli.py): an option a benchmark does not know is refused, not
dropped while the whole benchmark runs with its defaults."""

import pytest

from tools.bench.cli import main


def test_an_unknown_option_is_refused_before_anything_runs(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["robustness", "--bogus"])
    assert exc.value.code == 2
    assert "unrecognized arguments: --bogus" in capsys.readouterr().err


def test_an_unknown_benchmark_is_refused():
    assert main(["nosuch"]) == 2
