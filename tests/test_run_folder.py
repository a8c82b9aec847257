"""sim.run into an earlier run's folder: README's "--config DIR/config.yaml reproduces that run exactly"
keeps the earlier run's video; nothing that run computed is lost (sim/run_folder.py)."""

import json

import pytest

from sim import run as sim_run
from sim.outputs import MARKER

_SMALL = ["--video-size", "96x64", "--video-fps", "10"]


def _first_run(tmp_path, *media):
    out = tmp_path / "pd-bump"
    assert sim_run.main(["--ctrl", "pd", "--road", "bump", "--duration", "0.3", "--out", str(out), *media]) == 0
    return out, {path.name: path.read_bytes() for path in out.iterdir()}


@pytest.mark.render
def test_reproducing_a_run_keeps_its_video(tmp_path, capsys):
    out, before = _first_run(tmp_path, "--video", *_SMALL)
    assert sim_run.main(["--config", str(out / "config.yaml"), "--out", str(out)]) == 0
    after = {path.name: path.read_bytes() for path in out.iterdir()}
    assert after["video.mp4"] == before["video.mp4"]
    assert after["trace.csv"] == before["trace.csv"] and after["config.yaml"] == before["config.yaml"]
    # recorded in the new manifest, so that a later run may replace the folder again
    assert "video.mp4" in json.loads(after[MARKER])["files"]
    assert sim_run.main(["--config", str(out / "config.yaml"), "--out", str(out), "--still", "0.2"]) == 0
    assert {"video.mp4", "still-0.2s.png"} <= {path.name for path in out.iterdir()}


def test_another_config_is_refused_before_any_work_naming_the_files_it_would_lose(tmp_path, capsys):
    out, before = _first_run(tmp_path, "--still", "0.2", *_SMALL)
    capsys.readouterr()
    assert sim_run.main(["--config", str(out / "config.yaml"), "--out", str(out), "--set", "plant.m1=3000"]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "still-0.2s.png of an earlier run with another config" in err
    assert {path.name: path.read_bytes() for path in out.iterdir()} == before
    # with the option that writes it again, the folder is replaced as before
    assert sim_run.main(["--config", str(out / "config.yaml"), "--out", str(out), "--set", "plant.m1=3000",
                         "--still", "0.1", "--still", "0.2", *_SMALL]) == 0
    assert (out / "trace.csv").read_bytes() != before["trace.csv"] and (out / "still-0.1s.png").is_file()


def test_the_same_config_with_other_results_is_refused_and_changes_nothing(tmp_path, capsys, monkeypatch):
    """The code changed between the runs (here: the trace written differs): the video would not show it."""
    out, before = _first_run(tmp_path, "--still", "0.2", *_SMALL)
    write = sim_run._write_result

    def changed(folder, result, *rest):
        write(folder, result, *rest)
        with open(folder / "trace.csv", "a") as trace:
            trace.write("\n")

    monkeypatch.setattr(sim_run, "_write_result", changed)
    capsys.readouterr()
    assert sim_run.main(["--config", str(out / "config.yaml"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "trace.csv differs from the earlier run's with the same config" in err
    assert {path.name: path.read_bytes() for path in out.iterdir()} == before


@pytest.mark.render
@pytest.mark.parametrize("vehicle", ["half_bus"])
def test_the_bus_keeps_its_earlier_still_too(tmp_path, vehicle):
    out = tmp_path / "bus"
    common = ["--vehicle", vehicle, "--ctrl", "passive", "--road", "bump", "--duration", "0.3", "--out", str(out)]
    assert sim_run.main([*common, "--still", "0.1", *_SMALL]) == 0
    still = (out / "still-0.1s.png").read_bytes()
    assert sim_run.main(common) == 0
    assert (out / "still-0.1s.png").read_bytes() == still
