"""The library's layout rules (issue 21): no module over 400 lines, no module reaching into another's
private names, no import circle among the modules' top-level imports."""
import ast
import functools
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGES = ("models", "controllers", "sim", "render")
MAX_LINES = 400


def _library_files() -> list[pathlib.Path]:
    listed = subprocess.run(["git", "ls-files", *(f"{p}/*.py" for p in PACKAGES)], cwd=ROOT,
                            capture_output=True, text=True, check=True).stdout.split()
    return [ROOT / f for f in listed if (ROOT / f).exists()]


def _module_name(path: pathlib.Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def _ours(module: str | None) -> bool:
    return bool(module) and module.split(".")[0] in PACKAGES


FILES = _library_files()
MODULES = {_module_name(f) for f in FILES}
# each library file parsed once for the rules below (~1.2 s of CPU for the ~200 files), the trees only read
_parse = functools.lru_cache(maxsize=None)(ast.parse)


def test_the_library_is_found():
    assert len(FILES) > 100 and "sim.run" in MODULES  # the rules below would pass on an empty list


def test_no_module_is_over_400_lines():
    long = {str(f.relative_to(ROOT)): n for f in FILES if (n := len(f.read_text().splitlines())) > MAX_LINES}
    assert not long, f"modules over {MAX_LINES} lines: {long}"


def _private_reaches(source: str, own: str) -> list[str]:
    """``from m import _x`` and ``alias._x`` where ``alias`` names another project module than ``own``."""
    tree = _parse(source)
    aliases = {}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if _ours(a.name) and a.asname:
                    aliases[a.asname] = a.name
        elif isinstance(node, ast.ImportFrom) and _ours(node.module) and node.level == 0:
            for a in node.names:
                if _is_private(a.name):
                    found.append(f"from {node.module} import {a.name}")
                elif f"{node.module}.{a.name}" in MODULES:
                    aliases[a.asname or a.name] = f"{node.module}.{a.name}"
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and _is_private(node.attr)
                and aliases.get(node.value.id, own) != own):
            found.append(f"{node.value.id}.{node.attr} ({aliases[node.value.id]})")
    return found


@pytest.mark.slow  # 2.2-2.5 s of CPU (measured at load 6-7): every module's syntax tree
def test_no_module_imports_another_modules_private_names():
    reaches = {str(f.relative_to(ROOT)): r for f in FILES if (r := _private_reaches(f.read_text(), _module_name(f)))}
    assert not reaches, f"private names used across modules: {reaches}"


def _top_level_imports(path: pathlib.Path) -> set[str]:
    """The project modules a module imports when it is imported (not those imported inside functions)."""
    edges = set()
    for node in _parse(path.read_text()).body:
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and _ours(node.module):
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        else:
            continue
        edges.update(n for n in names if n in MODULES)
    edges.discard(_module_name(path))
    return edges


def test_no_import_circle():
    graph = {_module_name(f): _top_level_imports(f) for f in FILES}
    # a package's __init__ imported by its own submodules is Python's normal order, not a circle
    for module, edges in graph.items():
        graph[module] = {e for e in edges if not module.startswith(e + ".")}
    state, stack = {}, []

    def visit(module):
        state[module] = "open"
        stack.append(module)
        for target in sorted(graph.get(module, ())):
            if state.get(target) == "open":
                pytest.fail("import circle: " + " -> ".join(stack[stack.index(target):] + [target]))
            if target not in state:
                visit(target)
        stack.pop()
        state[module] = "done"

    for module in sorted(graph):
        if module not in state:
            visit(module)


def test_the_private_reach_finder_finds_both_forms():
    """The rule above would pass if the finder found nothing: it must see both ways of reaching in."""
    source = "import sim.analysis.frequency as fr\nfrom sim.analysis.comfort import _design\nfr._x()\n"
    assert _private_reaches(source, "sim.probe") == ["from sim.analysis.comfort import _design",
                                                      "fr._x (sim.analysis.frequency)"]
    assert _private_reaches(source, "sim.analysis.frequency") == ["from sim.analysis.comfort import _design"]


def _bench_modules_tests_import() -> list[str]:
    """The bench/ scripts a test module imports (``import name`` with bench/ on the path, or by file)."""
    stems = {p.stem for p in (ROOT / "bench").glob("*.py")}
    found = set()
    for test in (ROOT / "tests").glob("*.py"):
        text = test.read_text()
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.Import):
                found.update(a.name for a in node.names if a.name in stems)
            elif isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value.endswith(".py") \
                    and node.value[:-3] in stems and '"bench"' in text:
                found.add(node.value[:-3])
    return sorted(found)


@pytest.mark.slow  # imports torch and the benches in a subprocess (~10 s)
def test_a_bench_module_a_test_imports_leaves_the_environment_alone():
    """CI's 2 cores run the tests in xdist workers whose later subprocesses (sim.design's spawned workers, the
    doc-figure commands) inherit the worker's os.environ: a bench module that sets OPENBLAS_CORETYPE on import
    made those subprocesses' BLAS use other kernels than the worker's own, and 1e-12 checks between the two
    failed (CI at d526a01). The pins belong under ``if __name__ == "__main__"``."""
    import os
    import sys

    modules = _bench_modules_tests_import()
    assert {"nn_comfort_bus", "nn_bus_design", "bench_loops", "nonlinear_verdict"} <= set(modules), modules
    probe = ("import importlib.util, os, sys\n"
             "changed = []\n"
             f"for name in {modules!r}:\n"
             "    before = dict(os.environ)\n"
             "    spec = importlib.util.spec_from_file_location(name, os.path.join('bench', name + '.py'))\n"
             "    module = sys.modules[name] = importlib.util.module_from_spec(spec)  # dataclasses look it up\n"
             "    sys.path.insert(0, 'bench')\n"
             "    spec.loader.exec_module(module)\n"
             "    changed += [f'{name}: {k}' for k in set(os.environ) ^ set(before) | {k for k in before\n"
             "                if os.environ.get(k) != before[k]}]\n"
             "print('\\n'.join(changed))\n")
    keep = {k: v for k, v in os.environ.items() if k in ("HOME", "PATH", "MUJOCO_GL", "PYTHONPATH")}
    done = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, env=keep,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "", f"bench modules that change os.environ on import: {done.stdout}"
