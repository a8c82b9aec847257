"""Commands that run the quarter bus only refuse a bus config in one line, instead of running the quarter bus."""

import pytest

from sim import benchmark, train
from sim.batch import __main__ as batch
from sim.config import load_config
from sim.errors import ConfigError
from sim.envs.setup import Setup

_BUS_CONFIG = "run:\n  vehicle: full_bus\n"


# sim.train runs every vehicle now: nn and nn_coupled (tests/test_train_vehicles.py), rl (tests/test_envs_bus.py).
@pytest.mark.parametrize("main, argv", [
    (benchmark.main, ["--out", "{tmp}/bench", "--config", "{config}"]),
    (batch.main, ["{sweep}", "--out", "{tmp}/sweep"]),
], ids=["benchmark", "batch"])  # sim.frequency runs every vehicle: tests/test_frequency_vehicles.py
def test_a_quarter_bus_command_refuses_a_bus_config(tmp_path, capsys, main, argv):
    config = tmp_path / "bus.yaml"
    config.write_text(_BUS_CONFIG)
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(f"controllers: [pid]\nbase_config: {config}\n")
    before = set(tmp_path.iterdir())
    code = main([a.format(tmp=tmp_path, config=config, sweep=sweep) for a in argv])
    err = capsys.readouterr().err
    assert code == 2
    assert "run.vehicle: 'full_bus'" in err and "quarter_bus only" in err
    assert len(err.strip().splitlines()) == 1
    assert set(tmp_path.iterdir()) == before  # nothing written


def test_the_gym_environments_refuse_a_bus_config():
    with pytest.raises(ConfigError, match=r"run.vehicle: 'full_bus': sim.envs runs the quarter_bus only"):
        Setup("step", load_config(None, ["run.vehicle=full_bus"]))

