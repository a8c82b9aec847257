"""numba's on-disk cache, keyed on the source of everything a compiled function inlines.

numba stamps a cached function with the hash of its own file only. A kernel that calls a
compiled function of another module (``compiled_loop._body_episode`` calls ``compiled_laws.law``)
has that function compiled into it, so after the other module changes the cache still serves
the old code. ``cached_njit`` is ``numba.njit(cache=True)`` with a stamp that hashes the
function's file and, transitively, every module of the project that a module holding compiled
code imports (found in its import statements, so constants imported by name count too).
Library modules (the standard library, numpy, numba ...) are left out: their versions are
numba's own business.

``variant`` makes a second cached dispatcher from a cached function's source with some of its globals
replaced (``sim.batch.compiled_laws.for_law``: a kernel that calls one family of control laws only), cached
under its own name.

The locators are numba's own (``NUMBA_CACHE_DIR``, the ``__pycache__`` beside the file, the
user-wide cache), with the stamp replaced; they take only functions marked by ``cached_njit``.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib.util
import pathlib
import sys
import sysconfig
import threading
import types

import numba
from numba.core import caching

_MARK = "_quarter_bus_import_stamp"
_ALSO = "_quarter_bus_stamp_also"  # a variant's replaced globals' (file, module): in its stamp too
_PROJECT_PACKAGES = ("models", "controllers", "sim", "render", "configs")
_LIBRARY_DIRS = tuple(pathlib.Path(sysconfig.get_paths()[key]).resolve()
                      for key in ("stdlib", "platstdlib", "purelib", "platlib"))


def cached_njit(function=None, **options):
    """``numba.njit(cache=True, **options)`` whose cache notices a change in any module the
    function's module imports (see the module text). Use as ``@cached_njit`` or
    ``@cached_njit(fastmath=False)``."""
    def decorate(function):
        setattr(function, _MARK, True)
        return numba.njit(cache=True, **options)(function)

    return decorate if function is None else decorate(function)


_VARIANTS: dict = {}
_VARIANTS_LOCK = threading.Lock()  # a dask worker's threads: one dispatcher per variant, compiled once


def variant(kernel, suffix: str, **names):
    """``kernel`` (a ``cached_njit`` dispatcher) compiled from the same source with the globals ``names``
    replaced (by the values given), one dispatcher per (kernel, suffix), made once. numba names a cache file
    by module, qualified name and line, so the variant's qualified name is the kernel's with ``__suffix``:
    each variant caches apart, under the kernel's source stamp (its file and what that imports) and that of
    each replaced global that is a compiled function (its module may be one the kernel's does not import).
    The globals are the module's as they are when the variant is made. A suffix names one set of
    replacements: asking again with other ones is an error, not the first set's dispatcher."""
    key = (kernel, suffix)
    with _VARIANTS_LOCK:
        if key not in _VARIANTS:
            _VARIANTS[key] = (_make_variant(kernel, suffix, names), names)
    made, replaced = _VARIANTS[key]
    if replaced.keys() != names.keys() or any(replaced[name] is not value for name, value in names.items()):
        raise ValueError(f"numba_cache.variant: {kernel.py_func.__qualname__}__{suffix} was made with other "
                         f"replacements of {sorted(replaced)}; give each set of replacements its own suffix")
    return made


def _make_variant(kernel, suffix: str, names: dict):
    py_func = kernel.py_func
    function = types.FunctionType(py_func.__code__, {**py_func.__globals__, **names},
                                  f"{py_func.__name__}__{suffix}", py_func.__defaults__, py_func.__closure__)
    function.__qualname__ = f"{py_func.__qualname__}__{suffix}"
    function.__doc__ = py_func.__doc__
    function.__kwdefaults__ = py_func.__kwdefaults__
    also = [((value.py_func.__code__.co_filename, value.py_func.__module__), *getattr(value.py_func, _ALSO, ()))
            for value in names.values() if hasattr(value, "py_func")]  # a replacement that is a variant: its own
    setattr(function, _ALSO, tuple(dict.fromkeys(pair for pairs in also for pair in pairs)))
    options = {name: value for name, value in kernel.targetoptions.items() if name != "nopython"}
    return cached_njit(function, **options)


def _is_library(name: str, path: pathlib.Path) -> bool:
    if name.partition(".")[0] in _PROJECT_PACKAGES:
        return False
    return any(path.is_relative_to(root) for root in _LIBRARY_DIRS)


@functools.lru_cache(maxsize=None)
def _imported_modules(path: pathlib.Path, package: str, mtime_ns: int, size: int) -> tuple[str, ...]:
    """The modules a source file imports (``from x import y``: x, and x.y if y is a module)."""
    names = []
    for node in ast.walk(ast.parse(path.read_bytes(), str(path))):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = importlib.util.resolve_name("." * node.level + (node.module or ""), package) \
                if node.level else node.module
            names.append(base)
            names += [f"{base}.{alias.name}" for alias in node.names]
    return tuple(names)


@functools.lru_cache(maxsize=None)  # where a module's file lies does not change in a process; its text may (digest)
def _module_file(name: str) -> pathlib.Path | None:
    top, _, rest = name.partition(".")
    if top in _PROJECT_PACKAGES and rest:  # by its path: find_spec("a.b.c") imports a.b (controllers.nn: torch)
        root = _module_file(top)
        if root is None:
            return None
        base = root.parent.joinpath(*rest.split("."))
        found = [path for path in (base.parent / f"{base.name}.py", base / "__init__.py") if path.is_file()]
        return found[0].resolve() if found else None
    try:
        spec = importlib.util.find_spec(name)
    except (ImportError, ValueError, AttributeError):
        return None
    if spec is None or not spec.origin or not spec.origin.endswith(".py"):
        return None
    path = pathlib.Path(spec.origin).resolve()
    return None if _is_library(name, path) else path


@functools.lru_cache(maxsize=None)
def _file_digest(path: pathlib.Path, mtime_ns: int, size: int) -> bytes:
    return hashlib.sha256(path.read_bytes()).digest()


def _package(path: pathlib.Path, module_name: str) -> str:
    return module_name if path.name == "__init__.py" else module_name.rpartition(".")[0]


def source_stamp(py_file: str, module_name: str, also: tuple = ()) -> str:
    """sha256 over the function's file and every project module reached through the imports of
    modules that use numba (a module that does not compile code inlines nothing of its imports);
    then, of ``also`` ((file, module) pairs: a variant's replaced globals), each not reached yet and
    what it reaches (after the rest: a variant whose globals the kernel's module imports keeps its stamp)."""
    start = pathlib.Path(py_file).resolve()
    seen, todo, digest = {start}, [(start, _package(start, module_name))], hashlib.sha256()
    starts = {start}
    pending = [(pathlib.Path(file).resolve(), module) for file, module in also]
    while todo or pending:
        if not todo:
            path, module = pending.pop(0)
            if path not in seen:
                seen.add(path)
                starts.add(path)
                todo.append((path, _package(path, module)))
            continue
        path, package = todo.pop()
        stat = path.stat()
        digest.update(str(path).encode() + b"\0" + _file_digest(path, stat.st_mtime_ns, stat.st_size))
        if path not in starts and b"numba" not in path.read_bytes():
            continue
        for name in _imported_modules(path, package, stat.st_mtime_ns, stat.st_size):
            found = _module_file(name)
            if found is not None and found not in seen:
                seen.add(found)
                todo.append((found, name if found.name == "__init__.py" else name.rpartition(".")[0]))
    return digest.hexdigest()


class _ImportStampMixin:
    """A numba locator that stamps with ``source_stamp`` and takes marked functions only."""

    def get_source_stamp(self):
        return source_stamp(self._py_file, self._module_name, self._also)

    @classmethod
    def from_function(cls, py_func, py_file):
        if not getattr(py_func, _MARK, False) or getattr(sys, "frozen", False):
            return None
        locator = super().from_function(py_func, py_file)
        if locator is not None:
            locator._module_name = py_func.__module__
            locator._also = getattr(py_func, _ALSO, ())
        return locator


def _numba_locator(name: str) -> type:
    """numba's locator class ``name`` (numba before 0.61 spelt them with a leading underscore)."""
    return getattr(caching, name, None) or getattr(caching, f"_{name}")


class _UserProvidedLocator(_ImportStampMixin, _numba_locator("UserProvidedCacheLocator")):
    pass


class _InTreeLocator(_ImportStampMixin, _numba_locator("InTreeCacheLocator")):
    pass


class _UserWideLocator(_ImportStampMixin, _numba_locator("UserWideCacheLocator")):
    pass


def _install() -> None:
    """Puts the locators first in numba's list (a private class attribute: numba reads it for
    every cached function unless NUMBA_CACHE_LOCATOR_CLASSES names other classes)."""
    locators = _numba_locator("CacheImpl")._locator_classes  # noqa: SLF001
    for locator in reversed((_UserProvidedLocator, _InTreeLocator, _UserWideLocator)):
        if locator not in locators:
            locators.insert(0, locator)


_install()
