"""Output folders: the one rule of every command that writes a folder (sim.run, sim.compare,
sim.benchmark, sim.batch, render.ci_artifacts).

A folder this project writes holds ``MARKER``, a JSON manifest of every file it wrote there
(path relative to the folder, and its sha256). An existing folder is replaced, resumed or
added to only when everything in it is a file its manifest lists, unchanged since it was
written; that is checked before anything is removed or written, and anything else (a file the
project did not write, a file edited since, a folder without a manifest) makes the command
refuse in one line (``UserError``: exit code 2) that names the folder and those files. The
working, home and root folders are never output folders. Nothing is created until the caller
has validated its input and asks for the folder.

Two ways of writing:

* ``staged_output_dir``: the command writes into a hidden staging folder beside the target,
  which replaces the target only when the command succeeds; the swap is made under a lock on
  the parent folder, so two commands finishing into the same folder at once each leave a
  complete folder (the later one wins). A staging folder left by a killed process (its process
  id no longer runs on this host) is removed by the next command writing beside it.
* ``OutputFolder.open``: a folder written in place, file by file (``sim.batch``, whose chunks
  must survive a killed process); each file goes to a temporary name, is recorded in the
  manifest, then renamed, so that the manifest always lists every file of the folder.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import pathlib
import secrets
import shutil
import socket
from collections.abc import Callable, Iterable

from sim.errors import UserError

MARKER = ".quarter-bus-output"
_FORMAT = "quarter-bus output manifest 1"
_STAGING = "quarter-bus-staging"
_OLD = "quarter-bus-old"
_TEMPORARY = ".quarter-bus-tmp-"
_NAMES_SHOWN = 4


def _host() -> str:
    return "".join(c if c.isalnum() else "_" for c in socket.gethostname())[:40] or "host"


def _sha256(path: pathlib.Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def read_manifest(folder: pathlib.Path) -> dict[str, str] | None:
    """{relative path: sha256} of the files the project wrote in ``folder``; None without a
    readable manifest (no marker, or the text marker of versions that kept no manifest)."""
    try:
        data = json.loads((pathlib.Path(folder) / MARKER).read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    if not isinstance(data, dict) or data.get("format") != _FORMAT or not isinstance(data.get("files"), dict):
        return None
    return {str(k): str(v) for k, v in data["files"].items()}


def _write_manifest(folder: pathlib.Path, files: dict[str, str], command: str) -> None:
    text = json.dumps({"format": _FORMAT, "written_by": command,
                       "note": "files quarter-bus wrote here; a later command replaces this folder only "
                               "while it holds nothing else",
                       "files": dict(sorted(files.items()))}, indent=1) + "\n"
    temporary = folder / f"{_TEMPORARY}{os.getpid()}-{secrets.token_hex(4)}"
    temporary.write_text(text)
    os.replace(temporary, folder / MARKER)


def _entries(folder: pathlib.Path) -> Iterable[str]:
    """Every file, link or other non-folder entry under ``folder`` (relative, '/'-separated),
    the marker excepted; folders themselves are not entries (an empty folder holds nothing)."""
    for root, dirs, files in os.walk(folder):
        base = pathlib.Path(root).relative_to(folder)
        for name in files + [d for d in dirs if os.path.islink(os.path.join(root, d))]:
            relative = (base / name).as_posix()
            if relative != MARKER:
                yield relative
        dirs[:] = [d for d in dirs if not os.path.islink(os.path.join(root, d))]


def _is_stale_temporary(relative: str) -> bool:
    """A temporary file of ours whose process is gone (a killed command's, never complete)."""
    name = relative.rsplit("/", 1)[-1]
    if not name.startswith(_TEMPORARY):
        return False
    pid = name[len(_TEMPORARY):].split("-", 1)[0]
    return pid.isdigit() and not _alive(int(pid))


def _never(_: str) -> bool:
    return False


def not_written_here(folder: pathlib.Path, may_differ: Callable[[str], bool] = _never,
                     may_keep: Callable[[str], bool] = _never) -> list[str]:
    """The entries of ``folder`` that its manifest does not vouch for: not listed (unless
    ``may_keep(path)``: a file the caller leaves alone), or listed but changed since (unless
    ``may_differ(path)``); every entry when there is no manifest."""
    folder = pathlib.Path(folder)
    manifest = read_manifest(folder)
    foreign = []
    for relative in sorted(_entries(folder)):
        if manifest is not None and _is_stale_temporary(relative):
            continue
        listed = None if manifest is None else manifest.get(relative)
        path = folder / relative
        if listed is None and may_keep(relative):
            continue
        if listed is None or path.is_symlink() or not path.is_file():
            foreign.append(relative)
        elif not may_differ(relative) and _sha256(path) != listed:
            foreign.append(f"{relative} (changed since written)")
    return foreign


def _refusal(given, option: str, foreign: list[str], manifest: bool) -> UserError:
    shown = ", ".join(foreign[:_NAMES_SHOWN]) + (f" and {len(foreign) - _NAMES_SHOWN} more"
                                                 if len(foreign) > _NAMES_SHOWN else "")
    why = "" if manifest else " and no manifest of what quarter-bus wrote"
    return UserError(f"{option} {str(given)!r}: holds files that are not an earlier run's output "
                     f"({shown}){why}; nothing was changed: move them away or choose another folder")


def check_output_dir(target, option: str = "--out", may_differ: Callable[[str], bool] = _never,
                     may_keep: Callable[[str], bool] = _never) -> pathlib.Path:
    """Checks, before any work and without writing, that ``target`` may become (or replace) an
    output folder: missing, empty, or holding only files its manifest lists (see the module text).

    Returns:
        The resolved path.

    Raises:
        UserError: one line naming the option, the folder and the files that are not the project's.
    """
    resolved = pathlib.Path(target).expanduser().resolve()
    if resolved == pathlib.Path.cwd().resolve() or resolved == resolved.parent or resolved == pathlib.Path.home():
        raise UserError(f"{option} {str(target)!r}: is the working, home or root folder; name a folder of its own")
    if resolved.exists():
        if not resolved.is_dir():
            raise UserError(f"{option} {str(target)!r}: exists and is not a folder")
        try:
            foreign = not_written_here(resolved, may_differ, may_keep)
        except OSError as error:
            raise UserError(f"{option} {str(target)!r}: cannot read it: {error.strerror or error}") from None
        if foreign:
            raise _refusal(target, option, foreign, read_manifest(resolved) is not None)
    return resolved


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True
    return True


def _remove_written(folder: pathlib.Path) -> bool:
    """Removes the files ``folder``'s manifest lists, the manifest, then the folders left empty.
    Returns True when ``folder`` is gone (it held nothing else)."""
    manifest = read_manifest(folder) or {}
    for relative in list(_entries(folder)):  # what is there, never a path the manifest merely names
        if relative in manifest or _is_stale_temporary(relative):
            with contextlib.suppress(OSError):
                (folder / relative).unlink()
    with contextlib.suppress(OSError):
        (folder / MARKER).unlink()
    for root, _, _ in sorted(os.walk(folder), key=lambda entry: -len(entry[0])):
        with contextlib.suppress(OSError):
            os.rmdir(root)
    return not folder.exists()


def clean_stale(parent: pathlib.Path) -> None:
    """Removes the staging and replaced folders that processes of this host which no longer run
    left in ``parent`` (a killed command's); only what their manifests list is removed."""
    host = _host()
    try:
        entries = list(pathlib.Path(parent).iterdir())
    except OSError:
        return
    for entry in entries:
        name = entry.name
        for kind in (_STAGING, _OLD):
            tag = f".{kind}-{host}-"
            if name.startswith(".") and tag in name and entry.is_dir() and not entry.is_symlink():
                pid = name.split(tag, 1)[1].split("-", 1)[0]
                if pid.isdigit() and not _alive(int(pid)) and (entry / MARKER).is_file():
                    if kind == _STAGING:  # made by mkdir under our own name: all of it is ours
                        shutil.rmtree(entry, ignore_errors=True)
                    else:
                        _remove_written(entry)


@contextlib.contextmanager
def _locked(folder: pathlib.Path):
    """An exclusive lock on ``folder`` (flock on the folder itself: no lock file is left)."""
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock; the renames are still each atomic
        yield
        return
    handle = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(handle, fcntl.LOCK_EX)
        yield
    finally:
        os.close(handle)  # releases the lock


def _record_all(folder: pathlib.Path, command: str) -> None:
    files = {relative: _sha256(folder / relative) for relative in _entries(folder)
             if not (folder / relative).is_symlink()}
    _write_manifest(folder, files, command)


@contextlib.contextmanager
def staged_output_dir(target, command: str, option: str = "--out"):
    """Yields a fresh folder that replaces ``target`` only when the block succeeds.

    ``target`` is checked first (``check_output_dir``), before anything is created; its parent
    is created then. When the block ends, every file in the folder is recorded in its manifest
    and, under a lock on the parent, ``target`` is checked again and swapped for it. Nothing is
    left behind when the block fails (or is interrupted); an existing ``target`` is kept until
    the new one is complete.

    Raises:
        UserError: ``target`` may not be replaced, or its parent cannot be created or written.
    """
    given, target = target, check_output_dir(target, option)
    tag = f"{_host()}-{os.getpid()}-{secrets.token_hex(4)}"
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        clean_stale(target.parent)
        staging = target.parent / f".{target.name}.{_STAGING}-{tag}"
        staging.mkdir()
        _write_manifest(staging, {}, command)  # marks it as ours from the start (clean_stale)
    except OSError as error:
        raise UserError(f"{option} {str(given)!r}: cannot write there: {error.strerror or error}") from None
    try:
        yield staging
        _record_all(staging, command)
        with _locked(target.parent):
            check_output_dir(given, option)  # a command that finished meanwhile wrote only its own files
            if target.exists():
                old = target.parent / f".{target.name}.{_OLD}-{tag}"
                os.rename(target, old)
                os.rename(staging, target)
                if not _remove_written(old):  # a file appeared after the check: keep it, in view
                    kept = target.parent / f"{target.name}.kept-{tag}"
                    os.rename(old, kept)
                    print(f"{command}: files added to {given} while it was replaced are kept in {kept}")
            else:
                os.rename(staging, target)
    finally:
        if staging.exists():
            shutil.rmtree(staging, ignore_errors=True)


class OutputFolder:
    """A folder written in place, one file at a time, each recorded in the manifest before it
    appears under its name (see the module text). Create with ``OutputFolder.open``."""

    def __init__(self, path: pathlib.Path, command: str):
        self.path = path
        self.command = command
        self.files = read_manifest(path) or {}

    @classmethod
    def open(cls, target, command: str, option: str = "--out", replace: bool = False,
             may_differ: Callable[[str], bool] = _never, may_keep: Callable[[str], bool] = _never
             ) -> "OutputFolder":
        """Checks ``target`` like ``check_output_dir``, then creates it. Files for which
        ``may_differ(path)`` may have changed since written; files for which ``may_keep(path)``
        (paths the command never writes) may be anyone's and are left alone. With ``replace`` the
        files the manifest lists are removed first; otherwise they stay, to be added to.

        Raises:
            UserError: as ``check_output_dir``, or the folder cannot be created.
        """
        given, path = target, check_output_dir(target, option, may_differ, may_keep)
        try:
            if replace and path.exists():
                _remove_written(path)
            path.mkdir(parents=True, exist_ok=True)
            folder = cls(path, command)
            for relative in list(_entries(path)):
                if _is_stale_temporary(relative):
                    (path / relative).unlink(missing_ok=True)
            _write_manifest(path, folder.files, command)
        except OSError as error:
            raise UserError(f"{option} {str(given)!r}: cannot write there: {error.strerror or error}") from None
        return folder

    def temporary(self, relative: str) -> pathlib.Path:
        """A temporary path in the folder of ``relative`` (created), for ``commit``."""
        final = self.path / relative
        final.parent.mkdir(parents=True, exist_ok=True)
        suffix = "".join(final.suffixes)
        return final.with_name(f"{_TEMPORARY}{os.getpid()}-{secrets.token_hex(4)}{suffix}")

    def commit(self, temporary: pathlib.Path, relative: str) -> pathlib.Path:
        """Records ``temporary`` in the manifest as ``relative``, then renames it there."""
        self.files[relative] = _sha256(temporary)
        _write_manifest(self.path, self.files, self.command)
        final = self.path / relative
        os.replace(temporary, final)
        return final

    def write_bytes(self, relative: str, data: bytes) -> pathlib.Path:
        temporary = self.temporary(relative)
        temporary.write_bytes(data)
        return self.commit(temporary, relative)

    def write_text(self, relative: str, text: str) -> pathlib.Path:
        return self.write_bytes(relative, text.encode())

    def remove(self, relative: str) -> None:
        """Removes a file the project wrote here (e.g. a damaged chunk about to be recomputed)."""
        if relative in self.files:
            (self.path / relative).unlink(missing_ok=True)
            del self.files[relative]
            _write_manifest(self.path, self.files, self.command)
