"""bench/nn_teacher_bus.py (issue 24): its trainings are the documented sim.train command with the teacher, its tables
are the tables alone, and bad input is one line and exit 2."""

import pathlib
import sys

import pytest
import torch

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

import nn_teacher_bus  # noqa: E402


def test_a_short_run_trains_with_the_teacher_and_prints_the_tables_alone(tmp_path, capsys):
    assert nn_teacher_bus.main(["--seeds", "1", "--iterations", "2000", "--vehicle", "half_bus", "--teacher",
                                "skyhook", "--folder", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    document = torch.load(tmp_path / "half_bus_skyhook_0.pt", weights_only=True)
    assert document["config"]["controllers"]["nn"]["teacher"] == "skyhook"
    assert document["training"]["vehicle"] == "half_bus" and document["training"]["seed"] == 0
    assert "--set controllers.nn.teacher=skyhook --set controllers.nn.init_seed=0" in document["training"]["command"]
    assert out.count("**nn taught by a comfort teacher on the half bus, ") == 2  # the bump and ISO C
    assert out.count("| nn, FEL, skyhook teacher, 2,000 steps, learning on line | 1 |") == 2
    assert out.count("| skyhook | 1 |") == 2 and out.count("| lqr (every corner) | 1 |") == 2
    assert "trained 2000 iterations" not in out  # the training's line goes to stderr
    assert out.count("| skyhook, c_sky x 10 (184,000 N s/m) | 1 |") == 2  # the config's c_sky, 18 400, times 10


def test_the_stiff_rows_multiply_the_configs_skyhook_gain(monkeypatch):
    from controllers.skyhook import SkyhookParams
    from sim import config as sim_config

    assert nn_teacher_bus.skyhook_c_sky() == SkyhookParams().c_sky == 18_400.0
    real = sim_config.load_config
    monkeypatch.setattr(sim_config, "load_config", lambda path, overrides=(): real(path, ["controllers.skyhook.c_sky=9000"]))
    assert nn_teacher_bus.skyhook_c_sky() == 9000.0  # read from the config, not written in the bench


@pytest.mark.parametrize("argv", [["--seeds", "0"], ["--iterations", "0"], ["--teacher", "pid"],
                                  ["--vehicle", "quarter_bus"]])
def test_bad_input_is_one_line_and_exit_2(argv, capsys):
    assert nn_teacher_bus.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err


@pytest.mark.slow  # one 50,000-step bus training, about 10 s
def test_the_p_teachers_seed_0_is_the_shipped_bus_network_bit_for_bit(tmp_path):
    from sim import train

    path = tmp_path / "half_bus_p_0.pt"
    assert train.main(nn_teacher_bus.training_argv("half_bus", "p", 0, nn_teacher_bus.ITERATIONS, path)) == 0
    trained = torch.load(path, weights_only=False)
    shipped = torch.load(ROOT / "controllers" / "weights" / "nn_half_bus.pt", weights_only=False)
    assert trained["sizes"] == shipped["sizes"] and trained["inputs"] == shipped["inputs"]
    for name, tensor in shipped["weights"].items():
        assert torch.equal(trained["weights"][name], tensor), name
