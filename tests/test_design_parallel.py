"""python -m sim.design on several processes and on a dask cluster: every output file byte for byte
that of the run in one process (the journals aside: Optuna stamps each record with its time and writer)."""

import pathlib
import textwrap

import pytest

from sim.design import __main__ as design
from tests.design_support import use_small_lq_sweep

_STUDY = """
name: tiny-parallel
roads: [{road_class: C, speed_m_s: 20.0}]
objectives: [wk_rms_body_acc_m_s2, rms_suspension_travel_m, mean_actuator_power_w]
families:
  skyhook: {c_sky: [100.0, 200000.0]}
  pd: {kp: [100.0, 1000000.0], kd: [100.0, 300000.0]}
  passive: {c1: [500.0, 20000.0], k1: [10000.0, 200000.0]}
search: {trials: 40, population: 8, seed: 5}
verify: {points: 1, seeds: 2, duration_s: 3.0}
"""


def _files(out: pathlib.Path) -> dict[str, bytes]:
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*"))
            if p.is_file() and p.suffix != ".journal"}


def _run(tmp_path, name, *options) -> dict[str, bytes]:
    study = tmp_path / "study.yaml"
    study.write_text(textwrap.dedent(_STUDY))
    out = tmp_path / name
    assert design.main([str(study), "--out", str(out), "--quiet", "--no-plots", *options]) == 0
    journals = sorted(p.name for p in (out / "study").glob("*.journal"))
    assert journals == ["passive.journal", "pd.journal", "skyhook.journal"]  # one file per family
    return _files(out)


@pytest.fixture(scope="module", autouse=True)
def _small_lq_sweep():
    """Every run of the module's study with the LQ sweep cut (tests/design_support.py): written in the main
    process, not by the workers, its lq_front.csv is compared with the rest."""
    with pytest.MonkeyPatch.context() as patcher:
        use_small_lq_sweep(patcher)
        yield


@pytest.fixture(scope="module")
def study_folder(tmp_path_factory):
    """(the folder, the study run there in one process): the reference both the local workers and the dask
    cluster are held to, run once; they run the same study file there (its path is in the outputs)."""
    folder = tmp_path_factory.mktemp("design_parallel")
    return folder, _run(folder, "one", "--workers", "1")


@pytest.mark.slow  # ~5 s: the study on a fork server and two workers (and the one-process run, shared)
def test_two_local_workers_write_what_one_process_writes(study_folder):
    folder, one = study_folder
    two = _run(folder, "two", "--workers", "2")
    assert set(one) == set(two) and "verification.csv" in one and "fronts.parquet" in one
    assert [name for name in one if one[name] != two[name]] == []


@pytest.mark.slow
@pytest.mark.cluster
def test_a_dask_cluster_writes_what_one_process_writes_and_hands_the_journals_back(study_folder):
    from distributed import LocalCluster

    folder, one = study_folder
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      protocol="tcp://", host="127.0.0.1") as cluster:
        dask = _run(folder, "dask", "--scheduler", cluster.scheduler_address)
        again = _run(folder, "dask", "--scheduler", cluster.scheduler_address)  # resumed: nothing left to run
    assert [name for name in one if one[name] != dask.get(name)] == [] and set(one) == set(dask)
    assert again == dask


@pytest.mark.parametrize("options, pattern", [
    (["--workers", "0"], "--workers 0: must be >= 1"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:8786"], "--workers and --scheduler exclude each other"),
    (["--scheduler", "tcp://host"], "--scheduler 'tcp://host': not a scheduler address: no ':PORT'"),
    (["--scheduler", "tcp://127.0.0.1:1"], "connection refused (nothing listens on that port)"),
])
def test_bad_workers_or_scheduler_is_one_line_and_exit_2_before_any_work(tmp_path, capsys, options, pattern):
    study = tmp_path / "study.yaml"
    study.write_text(textwrap.dedent(_STUDY))
    out = tmp_path / "out"
    assert design.main([str(study), "--out", str(out), "--quiet", *options]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and pattern in err, err
    assert not out.exists()
