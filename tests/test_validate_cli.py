"""``python -m sim.validate``'s progress bar: every run counted on a terminal, nothing on a pipe."""

import os
import select
import subprocess
import sys

import pytest

from sim import validate

SHORT = "simulation: {duration_s: 0.3}\n"  # the hump and the pothole start at 0.2 s


@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_without_a_terminal_the_bar_is_off_and_the_tables_on_stdout(tmp_path, capsys):
    (tmp_path / "short.yaml").write_text(SHORT)
    assert validate.main(["--vehicle", "half_bus", "--config", str(tmp_path / "short.yaml")]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""
    assert captured.out.startswith("Half bus: model error") and "0.3 s" in captured.out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="a pseudo-terminal of Linux's termios")
@pytest.mark.slow  # over ~1.5 s: the fast tier is the quick check (pyproject.toml markers)
def test_on_a_terminal_the_bar_counts_every_run_on_stderr(tmp_path):
    import fcntl
    import struct
    import termios

    (tmp_path / "short.yaml").write_text(SHORT)
    master, slave = os.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))  # tqdm draws nothing in 0 columns
    process = subprocess.Popen([sys.executable, "-m", "sim.validate", "--vehicle", "half_bus", "--config",
                                str(tmp_path / "short.yaml")], stdout=subprocess.PIPE, stderr=slave)
    os.close(slave)
    err = b""
    while select.select([master], [], [], 120)[0]:
        try:
            chunk = os.read(master, 4096)
        except OSError:  # the child closed the terminal
            break
        if not chunk:
            break
        err += chunk
    out = process.communicate(timeout=120)[0].decode()
    assert process.returncode == 0
    # Half bus, default: 6 runs at 1 ms, 3 open-loop runs at 0.1 ms, the recorded road's run.
    assert "half_bus: 100%" in err.decode() and "10/10" in err.decode()
    assert "|" in out and "100%" not in out
