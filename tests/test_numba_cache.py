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


def _call(folder: pathlib.Path, call: str = _CALL) -> tuple[float, int]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(folder), str(_ROOT)])}
    env.pop("NUMBA_CACHE_DIR", None)
    # No .pyc: the edit keeps the file's size and may fall in the same second as the first import, and
    # Python would then take the stale bytecode (its check is mtime in seconds and size), GAIN still 2.0
    # (seen once in CI: (4.0, 0) for (6.0, 0)). numba's cache, what this test is about, is kept.
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    done = subprocess.run([sys.executable, "-c", call], cwd=folder, env=env, capture_output=True, text=True,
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


_VARIANT_LAW = _LAW + textwrap.dedent("""
    @cached_njit
    def other_law(x):
        return x * {offset}
""")
_VARIANT_CALL = ("import kernel_module, law_module; from controllers.numba_cache import variant; "
                 "kernel = variant(kernel_module.episode, 'other', law=law_module.other_law); value = kernel(1.0); "
                 "assert not kernel_module.episode.signatures, 'the kernel itself compiled'; "
                 "print(value, sum(kernel.stats.cache_hits.values()))")


@pytest.mark.slow  # fresh interpreters: over ~1.5 s
def test_a_variant_runs_its_own_globals_caches_apart_and_notices_an_edit(tmp_path):
    """``numba_cache.variant`` (``compiled_laws.for_law``'s kernels of one law family): the kernel's source with
    ``law`` replaced, cached under its own name (a second process loads it), recompiled when the module it
    inlines changes, and the kernel's own compiled code (the cache's other entry) is not what it runs."""
    (tmp_path / "kernel_module.py").write_text(_KERNEL)
    (tmp_path / "law_module.py").write_text(_VARIANT_LAW.format(gain=2.0, offset=3.0))
    assert _call(tmp_path) == (8.0, 0)                         # the kernel: (1 + 3) * 2, cached
    assert _call(tmp_path, _VARIANT_CALL) == (6.0, 0)          # the variant: 1 * 3 * 2, not the kernel's entry
    assert _call(tmp_path, _VARIANT_CALL) == (6.0, 1)          # loaded from its own cache entry
    assert _call(tmp_path) == (8.0, 1)                         # the kernel's entry kept
    (tmp_path / "law_module.py").write_text(_VARIANT_LAW.format(gain=2.0, offset=5.0))
    assert _call(tmp_path, _VARIANT_CALL) == (10.0, 0)         # the inlined module changed: compiled again
    assert _call(tmp_path, _VARIANT_CALL) == (10.0, 1)


_PID_RUN = textwrap.dedent("""
    import json, sys
    from sim import run
    from sim.batch import compiled_episode, compiled_laws, compiled_loop, full_mpc_law, mpc_law, nn_law, rl_law
    out = sys.argv[1]
    assert run.main(["--ctrl", "pid", "--vehicle", sys.argv[2], "--duration", "0.05", "--out", out]) == 0
    print(json.dumps({
        "loop": json.load(open(out + "/metrics.json"))["loop"],
        "compiled": [name for name, kernel in [
            ("law", compiled_laws.law), ("law_with_body", compiled_laws.law_with_body),
            ("mpc_family", compiled_laws.mpc_family), ("nn_family", compiled_laws.nn_family),
            ("rl_family", compiled_laws.rl_family), ("mpc_law.step", mpc_law.step),
            ("full_mpc_law.step", full_mpc_law.step), ("nn_law.step", nn_law.step), ("rl_law.step", rl_law.step),
            ("_quarter_episode", compiled_episode._quarter_episode),
            ("_body_episode", compiled_loop._body_episode)] if kernel.signatures],
        "core": compiled_laws.for_law(compiled_episode._quarter_episode if sys.argv[2] == "quarter_bus"
                                      else compiled_loop._body_episode, compiled_laws.PID).signatures != []}))
""")


@pytest.mark.slow  # a fresh interpreter and a run: over ~1.5 s
@pytest.mark.parametrize("vehicle", ["quarter_bus", "full_bus"])
def test_a_pid_run_compiles_the_core_laws_alone(tmp_path, vehicle):
    """A PID run's compiled episode is the kernel of the core family (``compiled_laws.for_law``): neither the
    kernel that dispatches every law nor mpc's, the networks' or rl's laws are compiled (or loaded from the
    cache) in its process; so a first run from a fresh clone compiles none of them."""
    import json

    env = {**os.environ, "PYTHONPATH": str(_ROOT)}
    done = subprocess.run([sys.executable, "-c", _PID_RUN, str(tmp_path / "out"), vehicle], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    found = json.loads(done.stdout.strip().splitlines()[-1])
    assert found["loop"] == "compiled episode loop", found
    assert found["compiled"] == [] and found["core"], found


_FAR_LAW = textwrap.dedent("""
    from controllers.numba_cache import cached_njit

    @cached_njit
    def far_law(x):
        return x * {factor}
""")
_FAR_CALL = ("import kernel_module, far_module; from controllers.numba_cache import variant; "
             "kernel = variant(kernel_module.episode, 'far', law=far_module.far_law); value = kernel(1.0); "
             "print(value, sum(kernel.stats.cache_hits.values()))")


@pytest.mark.slow  # fresh interpreters: over ~1.5 s
def test_a_variant_notices_an_edit_of_a_replacement_that_the_kernel_s_module_does_not_import(tmp_path):
    """The variant's stamp covers its replaced globals' modules too: ``far_module`` is not among the kernel
    module's imports, so the kernel's stamp alone would serve (1 * 7) * 2 after the edit to 11."""
    (tmp_path / "kernel_module.py").write_text(_KERNEL)
    (tmp_path / "law_module.py").write_text(_LAW.format(gain=2.0, offset=1.0))
    (tmp_path / "far_module.py").write_text(_FAR_LAW.format(factor=7.0))
    assert _call(tmp_path, _FAR_CALL) == (14.0, 0)
    assert _call(tmp_path, _FAR_CALL) == (14.0, 1)
    (tmp_path / "far_module.py").write_text(_FAR_LAW.format(factor=11.0))
    assert _call(tmp_path, _FAR_CALL) == (22.0, 0)
    assert _call(tmp_path, _FAR_CALL) == (22.0, 1)


def test_threads_asking_for_one_variant_at_once_share_one_dispatcher():
    """A dask worker's threads run chunks at once: each asking ``for_law`` for the same family's kernel gets the
    same dispatcher (so it compiles once), not one each (seen: 7 of 8 threads made their own)."""
    import threading

    from controllers import numba_cache
    from sim.batch import compiled_laws

    got, barrier = [], threading.Barrier(8)
    kernel = numba_cache.cached_njit(lambda code: code)  # never called: nothing compiles

    def ask():
        barrier.wait()
        got.append(numba_cache.variant(kernel, "threads", law=compiled_laws.core_family))
    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        threads = [threading.Thread(target=ask) for _ in range(8)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
    finally:
        sys.setswitchinterval(interval)
    assert len({id(found) for found in got}) == 1, len({id(found) for found in got})


def test_a_suffix_asked_again_with_other_replacements_is_an_error():
    """A variant is made once per (kernel, suffix): a second set of replacements under the same suffix would get
    the first set's dispatcher, silently running other code; it is refused (the same set gets the same one)."""
    from controllers import numba_cache
    from sim.batch import compiled_laws

    kernel = numba_cache.cached_njit(lambda code: code)  # never called: nothing compiles
    first = numba_cache.variant(kernel, "once", law=compiled_laws.core_family)
    assert numba_cache.variant(kernel, "once", law=compiled_laws.core_family) is first
    with pytest.raises(ValueError, match="made with other replacements"):
        numba_cache.variant(kernel, "once", law=compiled_laws.nn_family)
    with pytest.raises(ValueError, match="made with other replacements"):
        numba_cache.variant(kernel, "once", law=compiled_laws.core_family, law_with_body=compiled_laws.core_family)
