"""Reading the files a user gives: regular files of bounded size, and YAML the config can use.

``yaml.safe_load`` accepts documents that no config can use and that break the code after it:
keys that are lists or numbers, 100 000 levels of nesting (a RecursionError), integers of
thousands of digits, aliases that expand a few lines into billions of nodes, or refer to
themselves. ``load_yaml`` reads YAML exactly as ``yaml.safe_load`` does, and refuses those in
one line (``ConfigError``) before anything is built from them. ``read_text`` refuses what is
not a regular file (``/dev/zero``, a pipe, a folder) and files over a size bound, before
reading.
"""

from __future__ import annotations

import os
import pathlib
import pickle
import stat
from typing import Any

import yaml

from sim.errors import ConfigError
from sim.limits import format_bytes

MAX_DEPTH = 64                 # nesting of mappings and lists, aliases expanded
MAX_NODES = 200_000            # scalars, lists and mappings, aliases expanded
MAX_INT = 2**63 - 1            # |integer| (a seed, a count): larger is a typo, never a value
_MAX_INT_TEXT = 80             # characters of an integer scalar read at all


def check_regular_file(path: str | pathlib.Path, what: str, limit_bytes: int) -> pathlib.Path:
    """Returns ``path`` when it is a regular file of at most ``limit_bytes``.

    Raises:
        ConfigError: missing, unreadable, not a regular file, or too large; one line naming it.
    """
    path = pathlib.Path(path)
    try:
        info = os.stat(path)
    except OSError as error:
        raise ConfigError(f"{path}: cannot read {what}: {error.strerror or error}") from None
    except ValueError:  # a NUL character
        raise ConfigError(f"{str(path)!r}: cannot read {what}: the path holds a NUL character") from None
    if stat.S_ISDIR(info.st_mode):
        raise ConfigError(f"{path}: cannot read {what}: Is a directory")
    if not stat.S_ISREG(info.st_mode):
        raise ConfigError(f"{path}: cannot read {what}: not a regular file (a device, pipe or socket); "
                          "give a file")
    if info.st_size > limit_bytes:
        raise ConfigError(f"{path}: {format_bytes(info.st_size)} is larger than a {what} may be "
                          f"(the limit is {format_bytes(limit_bytes)})")
    return path


def read_text(path: str | pathlib.Path, what: str, limit_bytes: int) -> str:
    """The UTF-8 text of a regular file of at most ``limit_bytes`` (``check_regular_file``).

    Raises:
        ConfigError: as ``check_regular_file``, or the file is not UTF-8 text.
    """
    path = check_regular_file(path, what, limit_bytes)
    try:
        with open(path, "rb") as handle:
            data = handle.read(limit_bytes + 1)
    except OSError as error:
        raise ConfigError(f"{path}: cannot read {what}: {error.strerror or error}") from None
    if len(data) > limit_bytes:  # it grew since the check
        raise ConfigError(f"{path}: larger than a {what} may be (the limit is {format_bytes(limit_bytes)})")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise ConfigError(f"{path}: not UTF-8 text (byte {error.start}); a {what} is a text file") from None


class _Loader(yaml.SafeLoader):
    """``yaml.safe_load``'s loader with the refusals of the module text; a key given twice in one
    mapping is an error too (PyYAML would keep the last one silently)."""

    _depth = 0

    def compose_node(self, parent, index):
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise yaml.composer.ComposerError(None, None, f"nested deeper than {MAX_DEPTH} levels",
                                                  self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":  # "<<: *base": its keys may be overridden
                continue
            if not isinstance(key_node, yaml.ScalarNode):
                kind = "a list" if isinstance(key_node, yaml.SequenceNode) else "a mapping"
                raise yaml.constructor.ConstructorError(
                    None, None, f"a key is {kind}; keys are names such as m1", key_node.start_mark)
            key = self.construct_object(key_node, deep=deep)
            if not isinstance(key, str):
                shown = repr(key) if len(repr(key)) <= 40 else f"{repr(key)[:40]}..."
                raise yaml.constructor.ConstructorError(
                    None, None, f"key {shown} is not a name (keys are words such as m1; quote it if it "
                    "is one)", key_node.start_mark)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"key {key!r} is given twice in one mapping", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep)

    def construct_yaml_int(self, node):
        text = self.construct_scalar(node)
        if len(text) > _MAX_INT_TEXT:
            raise yaml.constructor.ConstructorError(
                None, None, f"integer {text[:12]}... of {len(text)} characters is out of range "
                f"(|n| <= 2**63 - 1)", node.start_mark)
        value = super().construct_yaml_int(node)
        if abs(value) > MAX_INT:
            raise yaml.constructor.ConstructorError(
                None, None, f"integer {text[:24]}{'...' if len(text) > 24 else ''} is out of range (|n| <= 2**63 - 1)", node.start_mark)
        return value


_Loader.add_constructor("tag:yaml.org,2002:int", _Loader.construct_yaml_int)


def _check_expanded(root, source: str) -> None:
    """Refuses a node graph whose aliases expand beyond MAX_NODES or MAX_DEPTH, or loop."""
    done: dict[int, tuple[int, int]] = {}  # id -> (nodes, height), aliases expanded
    open_nodes: set[int] = set()

    def fail(node, problem):
        line = node.start_mark.line + 1 if node.start_mark else "?"
        return ConfigError(f"{source}: not valid YAML at line {line}: {problem}")

    def walk(node, depth):
        key = id(node)
        if key in done:
            nodes, height = done[key]
        else:
            if key in open_nodes:
                raise fail(node, "an alias refers to a mapping or list that holds it (a recursive structure)")
            open_nodes.add(key)
            children = ([c for pair in node.value for c in pair] if isinstance(node, yaml.MappingNode)
                        else node.value if isinstance(node, yaml.SequenceNode) else [])
            nodes, height = 1, 0
            for child in children:
                if depth + 1 > MAX_DEPTH:
                    raise fail(node, f"nested deeper than {MAX_DEPTH} levels (aliases expanded)")
                child_nodes, child_height = walk(child, depth + 1)
                nodes += child_nodes
                height = max(height, child_height + 1)
                if nodes > MAX_NODES:
                    raise fail(node, f"aliases expand it to more than {MAX_NODES:,} values")
            open_nodes.discard(key)
            done[key] = (nodes, height)
        if depth + height > MAX_DEPTH:
            raise fail(node, f"nested deeper than {MAX_DEPTH} levels (aliases expanded)")
        return nodes, height

    walk(root, 0)


# The documents read so far, by their text: a config is read again for every load_config (the defaults
# under every run of a sweep, a scan, a test), and its pure-Python parse (14 ms for default.yaml) cost
# sim.analysis.budget 40 % of its time. The value is kept pickled, so that every caller gets its own copy
# (20 us). Only what parsed is kept (an error is raised anew each time, naming its own source); texts of
# at most _KEPT_TEXT characters, _KEPT_DOCUMENTS of them (then the store starts over).
_PARSED: dict[str, bytes] = {}
_KEPT_DOCUMENTS = 64
_KEPT_TEXT = 256 * 1024


def load_yaml(text: str, source: str) -> Any:
    """``yaml.safe_load(text)`` with the refusals of the module text.

    Raises:
        ConfigError: ``{source}: not valid YAML at line N: <problem>``.
    """
    kept = _PARSED.get(text)
    if kept is not None:
        return pickle.loads(kept)
    value = _parse_yaml(text, source)
    if len(text) <= _KEPT_TEXT:
        if len(_PARSED) >= _KEPT_DOCUMENTS:
            _PARSED.clear()
        _PARSED[text] = pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
    return value


def _parse_yaml(text: str, source: str) -> Any:
    loader = None
    try:
        loader = _Loader(text)  # its reader refuses control characters already
        node = loader.get_single_node()
        if node is None:
            return None
        _check_expanded(node, source)
        return loader.construct_document(node)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark else ""
        if isinstance(error, yaml.reader.ReaderError):  # a control character: its line from its position
            where = f" at line {text.count(chr(10), 0, error.position) + 1}"
        problem = " ".join(str(getattr(error, "problem", None) or error).split())  # one line, always
        raise ConfigError(f"{source}: not valid YAML{where}: {problem}") from None
    except RecursionError:  # belt and braces: the depth bound above comes first
        raise ConfigError(f"{source}: not valid YAML: nested too deeply") from None
    finally:
        if loader is not None:
            loader.dispose()
