"""Shared pieces of the command-line entry points: one-line errors, plugins (output folders: sim.outputs)."""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import logging
import os
import pathlib
import sys
import warnings

from sim.errors import UserError

USER_ERROR_EXIT = 2


class ArgumentParser(argparse.ArgumentParser):
    """An argparse parser whose errors are one line on stderr and exit code 2."""

    def error(self, message: str):  # noqa: D401 - argparse's name
        self.exit(USER_ERROR_EXIT, f"{self.prog}: error: {message}\n")

    def parse_or_exit_code(self, argv):
        """Returns (args, None), or (None, exit code) after --help or a usage error."""
        try:
            return self.parse_args(argv), None
        except SystemExit as stop:
            return None, int(stop.code or 0)


def run_entry_point(prog: str, parser: ArgumentParser, argv, body) -> int:
    """The shape of every entry point's ``main``: parse ``argv``; pick the offscreen backend;
    import mujoco through ``render.backend`` (a broken backend is one line, not a traceback);
    return ``body(args)``. A UserError anywhere is one line on stderr and exit code 2."""
    args, code = parser.parse_or_exit_code(argv)
    if args is None:
        return code
    prepare_rendering_backend()
    try:
        from render.backend import import_mujoco  # here: render imports sim, not the reverse

        import_mujoco()
        return body(args)
    except UserError as error:
        return report_user_error(prog, error)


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
    print(f"{prog}: error: {error}", file=sys.stderr)
    return USER_ERROR_EXIT


def load_plugin(spec: str) -> None:
    """Imports a module name or a .py file, so that its controllers register themselves."""
    path = pathlib.Path(spec)
    try:
        if spec.endswith(".py"):
            if not path.is_file():
                raise UserError(f"--plugin {spec!r}: no such file")
            module_spec = importlib.util.spec_from_file_location(path.stem, path)
            module = importlib.util.module_from_spec(module_spec)
            sys.modules[path.stem] = module
            module_spec.loader.exec_module(module)
        else:
            importlib.import_module(spec)
    except UserError:
        raise
    except ModuleNotFoundError as error:
        raise UserError(f"--plugin {spec!r}: cannot import: {error}") from None
    except Exception as error:  # the user's own code failed while importing
        raise UserError(f"--plugin {spec!r}: failed while importing: {type(error).__name__}: {error}") from None


# The output-folder rule of every command is sim.outputs (check_output_dir, staged_output_dir).
