"""The compiled kernels' on-disk cache notices a change in a module that a kernel inlines.

numba stamps a cached function with its own file only: before controllers.numba_cache, editing
``compiled_laws.law`` left ``compiled_loop._body_episode`` running the old law from the cache.
Each step runs in a fresh interpreter, as a user's next command would."""

import os
import pathlib
import subprocess
import sys
import textwrap

import pytest

_ROOT = pathlib.Path(__file__).resolve().parent.parent

_KERNEL = textwrap.dedent("""
    from controllers.numba_cache import cached_njit
    from law_module import law, GAIN

    @cached_njit
    def episode(x):
        return law(x) * GAIN
""")
_LAW = textwrap.dedent("""
    from controllers.numba_cache import cached_njit

    GAIN = {gain}

    @cached_njit
    def law(x):
        return x + {offset}
""")
_CALL = ("import kernel_module; value = kernel_module.episode(1.0); "
         "print(value, sum(kernel_module.episode.stats.cache_hits.values()))")


def _call(folder: pathlib.Path) -> tuple[float, int]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(folder), str(_ROOT)])}
    env.pop("NUMBA_CACHE_DIR", None)
    # No .pyc: the edit keeps the file's size and may fall in the same second as the first import, and
    # Python would then take the stale bytecode (its check is mtime in seconds and size), GAIN still 2.0
    # (seen once in CI: (4.0, 0) for (6.0, 0)). numba's cache, what this test is about, is kept.
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    done = subprocess.run([sys.executable, "-c", _CALL], cwd=folder, env=env, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    value, hits = done.stdout.split()
    return float(value), int(hits)


@pytest.mark.parametrize("edit", ["function", "constant"])
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_editing_an_inlined_dependency_recompiles_the_kernel_that_inlines_it(tmp_path, edit):
    (tmp_path / "kernel_module.py").write_text(_KERNEL)
    (tmp_path / "law_module.py").write_text(_LAW.format(gain=2.0, offset=1.0))
    assert _call(tmp_path) == (4.0, 0)        # compiled, written to the cache
    assert _call(tmp_path) == (4.0, 1)        # the cache is used when nothing changed
    new = dict(gain=3.0, offset=1.0) if edit == "constant" else dict(gain=2.0, offset=5.0)
    (tmp_path / "law_module.py").write_text(_LAW.format(**new))
    expected = (1.0 + new["offset"]) * new["gain"]
    assert _call(tmp_path) == (expected, 0)   # the kernel's file is unchanged: numba alone would serve 4.0
    assert _call(tmp_path) == (expected, 1)


def test_the_project_s_kernels_are_cached_with_the_import_stamp():
    from controllers import numba_cache, rtrl_compiled, rtrl_coupled
    from sim.batch import compiled_laws, compiled_loop, linear_law, loop_kernels

    for module in (rtrl_compiled, rtrl_coupled, compiled_laws, compiled_loop, linear_law, loop_kernels):
        kernels = [value for value in vars(module).values() if hasattr(value, "py_func")
                   and value.py_func.__module__ == module.__name__]
        assert kernels, module.__name__
        for kernel in kernels:
            locator = kernel._cache._impl.locator  # noqa: SLF001
            assert isinstance(locator, numba_cache._ImportStampMixin), (module.__name__, kernel.__name__)  # noqa: SLF001
