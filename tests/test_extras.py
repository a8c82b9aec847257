"""A missing optional extra (pyproject's rl, dev) is one line naming the extra and its install, exit 2.

The missing package is simulated with ``sys.modules[name] = None`` (Python then refuses to import
it, as ModuleNotFoundError with ``name`` set, exactly as for a package that is not installed):
in-process for ``main(argv)``, in a fresh interpreter where the import of a module is tested.
"""

import re
import subprocess
import sys

import pytest

from sim.errors import MissingExtraError, UserError
from sim.extras import EXTRAS, require

INSTALL = r"pip install -e '\.\[rl\]' in a checkout, or pip install 'quarter-bus\[rl\]'"


@pytest.mark.parametrize("module", EXTRAS["rl"])
def test_train_rl_without_the_rl_extra_is_one_line_exit_2(monkeypatch, capsys, tmp_path, module):
    from sim import train

    monkeypatch.setitem(sys.modules, module, None)
    code = train.main(["--ctrl", "rl", "--iterations", "10", "--out", str(tmp_path / "rl.pt")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith("python -m sim.train: error: --ctrl rl needs the rl extra")
    assert f"({module} is not installed)" in err
    assert re.search(INSTALL, err), err
    assert not (tmp_path / "rl.pt").exists()


def test_a_half_installed_extra_names_the_missing_dependency(monkeypatch):
    pytest.importorskip("stable_baselines3")
    monkeypatch.delitem(sys.modules, "stable_baselines3", raising=False)
    monkeypatch.setitem(sys.modules, "cloudpickle", None)  # SB3 imports it at its own import
    for name in [m for m in sys.modules if m.startswith("stable_baselines3.")]:
        monkeypatch.delitem(sys.modules, name)
    with pytest.raises(MissingExtraError, match=r"needs the rl extra \(stable_baselines3 needs cloudpickle, which "
                                                r"is not installed\): " + INSTALL) as caught:
        require("rl", "stable_baselines3", "--ctrl rl")
    assert isinstance(caught.value, ImportError) and isinstance(caught.value, UserError)
    assert caught.value.name == "cloudpickle"


def _fresh(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)


def test_sim_envs_imports_without_gymnasium_and_its_envs_say_which_extra():
    result = _fresh(
        "import sys\n"
        "sys.modules['gymnasium'] = None\n"
        "import sim.envs\n"  # registers nothing, but imports: sim.envs.evaluate needs no Gymnasium
        "import sim.envs.evaluate\n"
        "print(len(sim.envs.ENV_IDS))\n"
        "for attempt in (lambda: sim.envs.make('quarter_bus/Step-v0'), lambda: __import__('sim.envs.quarter'),\n"
        "                lambda: __import__('sim.envs.vector')):\n"
        "    try:\n"
        "        attempt()\n"
        "    except ImportError as error:\n"
        "        print(type(error).__name__, error)\n")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[0] == "10"
    assert len(lines) == 4
    for line in lines[1:]:
        assert line.startswith("MissingExtraError sim.envs needs the rl extra (gymnasium is not installed): pip "
                               "install -e '.[rl]'"), line


def test_require_refuses_a_module_that_is_not_of_the_extra():
    with pytest.raises(ValueError, match=r"'numpy' is not a module of the 'rl' extra"):
        require("rl", "numpy")


def test_the_extras_are_pyproject_s():
    import pathlib

    tomllib = pytest.importorskip("tomllib", reason="tomllib is Python 3.11's; the project allows 3.10")

    pyproject = tomllib.loads((pathlib.Path(__file__).parents[1] / "pyproject.toml").read_text())
    declared = pyproject["project"]["optional-dependencies"]
    assert set(EXTRAS) == set(declared)
    names = {extra: {d.split(">")[0].split("<")[0].split("=")[0].strip().lower() for d in deps}
             for extra, deps in declared.items()}
    imports = {"gymnasium": "gymnasium", "stable_baselines3": "stable-baselines3", "pytest": "pytest",
               "pytest_benchmark": "pytest-benchmark", "hypothesis": "hypothesis", "mujoco_warp": "mujoco-warp"}
    for extra, modules in EXTRAS.items():
        assert {imports[m] for m in modules} <= names[extra], extra
