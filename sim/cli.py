"""Shared pieces of the command-line entry points: one-line errors, plugins (output folders: sim.outputs)."""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import logging
import os
import pathlib
import sys
import traceback
import warnings

from sim import PROJECT_PACKAGES
from sim.errors import RunsFailedError, UserError

USER_ERROR_EXIT = 2
FAILED_EXIT = 1        # a run that failed: it diverged, or a file could not be written while working
INTERRUPTED_EXIT = 130  # Ctrl-C, as a shell reports SIGINT
MAX_SEED = 2**32 - 1   # numpy's RandomState seeds
BUG_REPORT = ("this is a bug of quarter-bus, not of your input: please report it with the command line "
              "and the traceback below")


class ArgumentParser(argparse.ArgumentParser):
    """An argparse parser whose errors are one line on stderr and exit code 2."""

    def error(self, message: str):  # noqa: D401 - argparse's name
        self.exit(USER_ERROR_EXIT, f"{self.prog}: error: {message}\n")

    def parse_or_exit_code(self, argv):
        """Returns (args, None), or (None, exit code) after --help or a usage error.

        Every text value is checked for a NUL character, and every path (an option of
        ``type=pathlib.Path``) for a name or a length the file system cannot hold, so that such
        a path is a usage error here rather than an OSError deep in the work.
        """
        try:
            args = self.parse_args(argv)
            for name, value in vars(args).items():
                for item in value if isinstance(value, list) else [value]:
                    problem = _value_problem(item)
                    if problem:
                        self.error(f"argument --{name.replace('_', '-')}: {problem}")
            return args, None
        except SystemExit as stop:
            return None, int(stop.code or 0)


_NAME_MAX = 255    # bytes in one file name (Linux, macOS)
_PATH_MAX = 4096   # bytes in a whole path (Linux)


def _value_problem(value) -> str | None:
    """Why ``value`` (a parsed option) can never name a file or be one value, or None."""
    if isinstance(value, str) and "\0" in value:
        return f"{value!r} holds a NUL character"
    if isinstance(value, pathlib.PurePath):
        text = os.fsencode(str(value))
        if b"\0" in text:
            return f"{str(value)!r} holds a NUL character"
        longest = max((len(part) for part in text.split(b"/")), default=0)
        if longest > _NAME_MAX:
            return f"{str(value)[:60]!r}...: a name in the path is {longest} bytes long (the limit is {_NAME_MAX})"
        if len(text) > _PATH_MAX:
            return f"{str(value)[:60]!r}...: the path is {len(text)} bytes long (the limit is {_PATH_MAX})"
    return None


def seed(text: str) -> int:
    """argparse type of a ``--seed``: an integer in 0..2**32 - 1, numpy's range."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid seed {text!r}: an integer in 0..{MAX_SEED}") from None
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"seed {text} is out of range: an integer in 0..{MAX_SEED}")
    return value


def run_entry_point(prog: str, parser: ArgumentParser, argv, body) -> int:
    """The shape of every entry point's ``main``: parse ``argv``; pick the offscreen backend;
    import mujoco through ``render.backend`` (a broken backend is one line, not a traceback);
    return ``body(args)``.

    Every way out is one line on stderr and an exit code: bad input (a ``UserError`` anywhere)
    2; episodes the command needs that failed (``RunsFailedError``) 1; a file that cannot be read or written while working (``OSError``), or memory that runs out
    in spite of ``sim.limits``, 1; Ctrl-C 130 (the commands write through staging folders and
    temporary files, so nothing half-written is left). Anything else is a bug of the project:
    a line that says so and how to report it, then the traceback, and exit code 1.
    """
    try:
        args, code = parser.parse_or_exit_code(argv)
        if args is None:
            return code
        prepare_rendering_backend()
        from render.backend import import_mujoco  # here: render imports sim, not the reverse

        import_mujoco()
        return body(args)
    except UserError as error:
        return report_user_error(prog, error)
    except RunsFailedError as error:  # episodes the command needs diverged: a result, not a bug
        print(f"{prog}: {one_line(str(error))}", file=sys.stderr)
        return FAILED_EXIT
    except KeyboardInterrupt:
        print(f"{prog}: interrupted (Ctrl-C); nothing half-written was left", file=sys.stderr)
        return INTERRUPTED_EXIT
    except MemoryError:
        print(f"{prog}: error: out of memory (sim.limits refuses what it can estimate; this was beyond "
              "that)", file=sys.stderr)
        return FAILED_EXIT
    except OSError as error:  # the disk filled up, a folder vanished, a file became unreadable
        where = f" {one_line(str(error.filename))}" if getattr(error, "filename", None) else ""
        print(f"{prog}: error:{where} {error.strerror or error}", file=sys.stderr)
        return FAILED_EXIT
    except Exception as error:
        detail = " ".join(f"{type(error).__name__}: {error}".split())[:200]
        print(f"{prog}: internal error ({detail}); {BUG_REPORT}", file=sys.stderr)
        traceback.print_exc()
        return FAILED_EXIT


def prepare_rendering_backend() -> None:
    """Entry points run offscreen: EGL unless the user chose a backend.

    Also quiets dm_control's absl warnings and glfw's: a diverging run or a
    missing display is reported once, in our own words, instead.
    """
    os.environ.setdefault("MUJOCO_GL", "egl")
    logging.getLogger("absl").setLevel(logging.ERROR)
    # MUJOCO_GL=glfw without a display: glfw warns at every call; the backend's one line says why.
    warnings.filterwarnings("ignore", module="glfw")


def report_user_error(prog: str, error: Exception) -> int:
    print(f"{prog}: error: {one_line(str(error))}", file=sys.stderr)
    return USER_ERROR_EXIT


def one_line(text: str) -> str:
    """``text`` on one line: a line break a user typed (``--set 'a=1\\n'``) or a plugin's message
    holds is shown escaped, as ``\\n``, so that an error stays one line."""
    return text.replace("\r", "\\r").replace("\n", "\\n")


_PLUGIN_MODULES: set[str] = set()  # the module names load_plugin gave .py files (a later one may reuse one)


def load_plugin(spec: str) -> None:
    """Imports a module name or a .py file, so that its controllers register themselves.

    A file is imported under its stem, which must not be a module already imported or one of the
    project's packages: a ``controllers.py`` would replace the project's ``controllers``."""
    path = pathlib.Path(spec)
    try:
        if spec.endswith(".py"):
            if not path.is_file():
                raise UserError(f"--plugin {spec!r}: no such file")
            _check_plugin_name(spec, path.stem)
            _PLUGIN_MODULES.add(path.stem)
            module_spec = importlib.util.spec_from_file_location(path.stem, path)
            module = importlib.util.module_from_spec(module_spec)
            sys.modules[path.stem] = module
            module_spec.loader.exec_module(module)
        else:
            importlib.import_module(spec)
    except UserError:
        raise
    except SystemExit as stop:  # a plugin registers controllers; ending the program is an error
        raise UserError(f"--plugin {spec!r}: called sys.exit({stop.code!r}) while importing") from None
    except ModuleNotFoundError as error:
        raise UserError(f"--plugin {spec!r}: cannot import: {error}") from None
    except Exception as error:  # the user's own code failed while importing
        raise UserError(f"--plugin {spec!r}: failed while importing: {type(error).__name__}: {error}") from None


def _check_plugin_name(spec: str, name: str) -> None:
    """A .py plugin is imported under its file's stem: neither one of the project's packages nor a
    module already imported, which it would replace for everything imported after it."""
    if name in ("sim", *PROJECT_PACKAGES):
        what = f"the project's {name} package"
    elif name in sys.modules and name not in _PLUGIN_MODULES:
        what = f"the module {name} ({getattr(sys.modules[name], '__file__', None) or 'built in'})"
    else:
        return
    raise UserError(f"--plugin {spec!r}: its module name {name!r} is taken by {what}, which the file would "
                    "replace; rename the file (e.g. my_ctrl.py)")


# The output-folder rule of every command is sim.outputs (check_output_dir, staged_output_dir).
