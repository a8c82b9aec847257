"""Failures are failures: a diverged, meaningless or aborted run is never reported as a success,
and whatever can be checked before the work is (issue 9, "Failures are failures")."""

import json
import textwrap

import pandas as pd
import pytest

from sim import run
from sim.batch import __main__ as batch
from sim.batch import sweep as sweep_module


def _one_line(capsys, *needles):
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in err, err
    return err


def _write(tmp_path, text, name="sweep.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


# --- a diverged run -------------------------------------------------------------------------------

# PD with the paper's unlimited force on a 1 kg body: Kd / m1 is far beyond RK4 at 1 ms.
_DIVERGING = ["--ctrl", "pd", "--config", "configs/paper.yaml", "--set", "plant.m1=1.0", "--duration", "0.5"]


@pytest.mark.render
def test_render_still_of_a_diverged_run_reports_it_and_exits_1(tmp_path, capsys):
    from render import still

    out = tmp_path / "frame.png"
    assert still.main([*_DIVERGING, "--time", "0.1", "--video-size", "64x64", "--out", str(out)]) == 1
    assert "diverged" in _one_line(capsys, "pd")
    assert not out.exists() and list(tmp_path.iterdir()) == []


# --- too few steps for the metrics to mean anything -----------------------------------------------

@pytest.mark.parametrize("argv", [
    ["--duration", "0.005"],
    ["--set", "simulation.timestep_s=0.2", "--set", "simulation.control_period_s=0.2", "--duration", "0.2"],
], ids=["5_ms", "step_as_long_as_the_episode"])
def test_a_run_of_too_few_control_periods_is_bad_input(tmp_path, capsys, argv):
    out = tmp_path / "o"
    assert run.main([*argv, "--out", str(out)]) == 2
    _one_line(capsys, "simulation.duration_s", "at least 10 control periods")
    assert not out.exists()


def test_validate_refuses_a_1_ms_episode(tmp_path, capsys):
    from sim import validate

    config = tmp_path / "short.yaml"
    config.write_text("simulation: {duration_s: 0.001}\n")
    assert validate.main(["--config", str(config)]) == 2
    _one_line(capsys, "at least 10 control periods")


def test_a_sweep_of_too_short_episodes_is_bad_input(tmp_path, capsys):
    out = tmp_path / "o"
    path = _write(tmp_path, "controllers: [pid]\nduration_s: 0.002\n")
    assert batch.main([str(path), "--out", str(out), "--workers", "1", "--quiet"]) == 2
    _one_line(capsys, "at least 10 control periods")
    assert not out.exists()


# --- a plugin that ends the program ---------------------------------------------------------------

def test_a_plugin_that_exits_while_importing_is_an_error(tmp_path, capsys):
    plugin = tmp_path / "exits_at_import.py"
    plugin.write_text("import sys\nsys.exit(0)\n")
    out = tmp_path / "o"
    assert run.main(["--plugin", str(plugin), "--duration", "0.1", "--out", str(out)]) == 2
    _one_line(capsys, "--plugin", "sys.exit(0)")
    assert not out.exists()


@pytest.mark.parametrize("code", ["0", "None", "'bye'"])
def test_a_controller_that_exits_when_called_fails_its_run(tmp_path, capsys, code):
    plugin = tmp_path / f"exits_{abs(hash(code))}.py"
    name = f"quitter{abs(hash(code)) % 10**6}"
    plugin.write_text(textwrap.dedent(f"""
        import sys
        from controllers import Controller, register

        @register("{name}")
        class Quitter(Controller):
            def __call__(self, observation):
                sys.exit({code})
        """))
    out = tmp_path / "o"
    assert run.main(["--plugin", str(plugin), "--ctrl", name, "--duration", "0.1", "--out", str(out)]) == 1
    _one_line(capsys, "sys.exit")
    assert json.loads((out / "metrics.json").read_text())["status"] == "failed"


@pytest.mark.parametrize("method", ["__init__", "reset"])
def test_a_controller_that_exits_while_being_built_is_bad_input(tmp_path, capsys, method):
    plugin = tmp_path / f"exits_in_{method.strip('_')}.py"
    name = f"quitter_{method.strip('_')}"
    arguments = "self, *args, **kwargs" if method == "__init__" else "self"
    plugin.write_text(textwrap.dedent(f"""
        import sys
        from controllers import Controller, register

        @register("{name}")
        class Quitter(Controller):
            def {method}({arguments}):
                sys.exit(0)

            def __call__(self, observation):
                return 0.0
        """))
    out = tmp_path / "o"
    assert run.main(["--plugin", str(plugin), "--ctrl", name, "--duration", "0.1", "--out", str(out)]) == 2
    _one_line(capsys, "sys.exit(0)", name)
    assert not out.exists()


# --- roads that read files, checked before a sweep ------------------------------------------------

@pytest.mark.parametrize("content, needle", [(None, "absent.csv"), ("0.0,0.0\n1.0,nan\n2.0,0.0\n", "nan")],
                         ids=["missing", "nan"])
def test_a_sweep_checks_its_csv_roads_before_any_work(tmp_path, capsys, content, needle):
    csv = tmp_path / ("absent.csv" if content is None else "profile.csv")
    if content is not None:
        csv.write_text("distance_m,height_m\n" + content)
    path = _write(tmp_path, f"controllers: [passive, pid]\nduration_s: 0.1\nroads: {{csv: {{path: {str(csv)!r}}}}}\n")
    out = tmp_path / "o"
    assert batch.main([str(path), "--out", str(out), "--workers", "1", "--quiet"]) == 2
    assert needle in _one_line(capsys, "roads.csv").lower()
    assert not out.exists()


# --- keys of a controller that does not run ------------------------------------------------------

@pytest.mark.parametrize("argv, where", [
    (["--ctrl", "pid", "--set", "controllers.lqr.bogus=1"], "controllers.lqr.bogus"),
    (["--ctrl", "pid", "--set", "controllers.nn.init_scale=-1"], "controllers.nn.init_scale"),
    (["--ctrl", "pid", "--set", "controllers.skyhook.c_sky=text"], "controllers.skyhook.c_sky"),
], ids=["unknown_key", "bad_nn_value", "bad_type"])
def test_keys_of_a_controller_that_does_not_run_are_checked(tmp_path, capsys, argv, where):
    out = tmp_path / "o"
    assert run.main([*argv, "--duration", "0.1", "--out", str(out)]) == 2
    _one_line(capsys, where)
    assert not out.exists()


def test_every_section_of_every_shipped_config_is_valid():
    """check_controller_sections skips these (checking nn's would import torch): they must be valid."""
    import controllers
    from controllers.coupled import COUPLED  # the bus's whole-vehicle controllers (docs/coupled.md)
    from sim.config import CONFIG_DIR, load_config

    paths = sorted(CONFIG_DIR.glob("*.yaml"))
    assert {p.name for p in paths} >= {"default.yaml", "paper.yaml", "realistic.yaml"}
    for path in paths:
        for name, section in load_config(path, []).controllers.items():
            cls = COUPLED[name] if name in COUPLED else controllers.controller_class(name)
            cls.params_from_mapping(section, f"{path.name}: controllers.{name}")


@pytest.mark.parametrize("command", ["render.still", "sim.benchmark", "sim.batch", "sim.train", "sim.validate"])
def test_every_command_checks_the_sections_of_controllers_it_does_not_run(tmp_path, capsys, command):
    import importlib

    config = tmp_path / "extra.yaml"
    config.write_text("controllers: {lqr: {bogus: 1}}\n")
    out = tmp_path / "o"
    argv = {
        "render.still": ["--ctrl", "pid", "--config", str(config), "--out", str(tmp_path / "o.png")],
        "sim.benchmark": ["--ctrl", "pid", "--config", str(config), "--duration", "0.1", "--out", str(out)],
        "sim.batch": [str(_write(tmp_path, f"controllers: [pid]\nduration_s: 0.1\nbase_config: {str(config)!r}\n")),
                      "--out", str(out), "--workers", "1", "--quiet"],
        "sim.train": ["--config", str(config), "--iterations", "10", "--episode-s", "0.01", "--quiet",
                      "--out", str(tmp_path / "w.pt")],
        "sim.validate": ["--config", str(config)],
    }[command]
    module = importlib.import_module({"sim.batch": "sim.batch.__main__"}.get(command, command))
    assert module.main(argv) == 2
    _one_line(capsys, "controllers.lqr.bogus")
    assert {p.name for p in tmp_path.iterdir()} == {"extra.yaml", "sweep.yaml"}  # nothing written


# --- run ids and the code that computed them ------------------------------------------------------

_SWEEP = "controllers: [pid, nn]\nduration_s: 0.1\nplants:\n  - {m1: {values: [0, 0.1]}}\n"
_ARGV = ["--workers", "1", "--quiet", "--no-plots"]


def test_run_ids_and_rows_carry_the_code_version(tmp_path, monkeypatch):
    path = _write(tmp_path, _SWEEP)
    before = [r.run_id for r in sweep_module.load_sweep(path).runs]
    monkeypatch.setattr(sweep_module, "code_version", lambda: "0.1.0+changedcode")
    after = [r.run_id for r in sweep_module.load_sweep(path).runs]
    assert not set(before) & set(after)
    monkeypatch.undo()
    out = tmp_path / "o"
    assert batch.main([str(path), "--out", str(out), *_ARGV]) == 0
    table = pd.read_parquet(out / "results.parquet")
    assert set(table["code_version"]) == {sweep_module.code_version()}
    assert sweep_module.code_version().startswith("0.1.0+")


def test_a_sweep_resumed_after_the_code_changed_is_never_mixed_with_the_old_results(tmp_path, monkeypatch, capsys):
    path = _write(tmp_path, _SWEEP)
    out = tmp_path / "o"
    assert batch.main([str(path), "--out", str(out), *_ARGV]) == 0
    old_version = sweep_module.code_version()
    capsys.readouterr()
    monkeypatch.setattr(sweep_module, "code_version", lambda: "0.1.0+changedcode")  # rows read it there
    assert batch.main([str(path), "--out", str(out), *_ARGV]) == 2
    _one_line(capsys, "other code", old_version, "--force")
    assert batch.main([str(path), "--out", str(out), *_ARGV, "--force"]) == 0
    assert set(pd.read_parquet(out / "results.parquet")["code_version"]) == {"0.1.0+changedcode"}


# --- damaged chunk files -------------------------------------------------------------------------

def _damage_truncate(chunk):
    data = chunk.read_bytes()
    chunk.write_bytes(data[: len(data) // 2])


def _damage_garbage(chunk):
    chunk.write_bytes(b"not a parquet file at all")


def _damage_rows(chunk):
    """A well-formed parquet file whose rows are not those its checksum was made of."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pq.read_table(chunk)
    rows = table.to_pandas()
    rows["overshoot_pct"] = rows["overshoot_pct"] * 2
    changed = pa.Table.from_pandas(rows, preserve_index=False).replace_schema_metadata(table.schema.metadata)
    pq.write_table(changed, chunk)


@pytest.mark.parametrize("damage", [_damage_truncate, _damage_garbage, _damage_rows],
                         ids=["truncated", "garbage", "rows_changed"])
def test_a_damaged_chunk_is_computed_again_with_a_line_saying_so(tmp_path, capsys, damage):
    path = _write(tmp_path, _SWEEP)
    out = tmp_path / "o"
    assert batch.main([str(path), "--out", str(out), *_ARGV, "--chunk-size", "1"]) == 0
    expected = pd.read_parquet(out / "results.parquet").drop(columns="wall_time_s")
    chunk = sorted((out / "chunks").glob("*.parquet"))[0]
    damage(chunk)
    capsys.readouterr()
    assert batch.main([str(path), "--out", str(out), *_ARGV, "--chunk-size", "1"]) == 0
    err = capsys.readouterr().err
    assert f"chunk {chunk.name}" in err and "computed again" in err and "Traceback" not in err, err
    assert "to run in 1 chunks" in err, err  # only the damaged chunk
    pd.testing.assert_frame_equal(expected, pd.read_parquet(out / "results.parquet").drop(columns="wall_time_s"))


def test_the_rows_checksum_sees_the_last_bit_of_a_float_a_nan_and_a_changed_text():
    import numpy as np

    from sim.batch.results import _rows_digest

    rows = pd.DataFrame({"x": [0.1, 2.5, np.nan], "status": ["ok", "ok", "failed"], "n": [1, 2, 3]})
    digest = _rows_digest(rows)
    assert _rows_digest(rows.copy()) == digest
    changes = [("x", 0, np.nextafter(0.1, 1.0)), ("x", 2, 0.0), ("status", 1, "ok "), ("n", 2, 4)]
    for column, row, value in changes:
        changed = rows.copy()
        changed.loc[row, column] = value
        assert _rows_digest(changed) != digest, (column, row, value)
    assert _rows_digest(rows.rename(columns={"x": "y"})) != digest
