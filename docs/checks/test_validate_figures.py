"""README's and docs' validation figures against what ``python -m sim.validate`` prints by default.

Each figure README quotes is found by the words around it and compared, to the digits README
gives, with the rows of the default's tables that it covers: a figure that drifts from the
command's output, or a sentence that loses its figure, fails here. The same for the figures of
docs/model.md, docs/bus.md, docs/semiactive.md and docs/validation.md that the default prints
(README's pole table, the road drive, the quarter bus's poles, the bus's pole table, the recorded
road, the semi-active and bump-stop rows).
"""

import os
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
COMMAND = "python -m sim.validate"  # README's, as written: docs/checks/test_docs_examples.py leaves its run to this file
README = (ROOT / "README.md").read_text()


def tables(text: str) -> dict[str, list[dict[str, str]]]:
    """The markdown tables of ``text``, each under the last line of text above it, as rows of
    header -> cell."""
    found, title, lines = {}, None, text.splitlines()
    for i, line in enumerate(lines):
        if not line.startswith("|"):
            continue
        if i == 0 or not lines[i - 1].startswith("|"):
            title = next((above for above in reversed(lines[:i]) if above.strip()), "")
            header = [cell.strip() for cell in line.strip("|").split("|")]
            found[title] = []
        elif not set(line) <= set("|-: "):
            found[title].append(dict(zip(header, (cell.strip() for cell in line.strip("|").split("|")))))
    return found


def table(printed: dict, starts: str) -> list[dict[str, str]]:
    (rows,) = [rows for title, rows in printed.items() if title.startswith(starts)]
    return rows


def readme_figures(pattern: str) -> list[str]:
    match = re.search(pattern, " ".join(README.split()))
    assert match, f"README no longer says {pattern!r}"
    return list(match.groups())


def as_quoted(value: float, quoted: str) -> str:
    """``value`` to the significant digits of ``quoted`` (1.2e-5, 7e-11), in the same notation."""
    mantissa, exponent = quoted.split("e")
    digits = len(mantissa.replace(".", "").lstrip("0"))
    ours_mantissa, ours_exponent = f"{value:.{digits - 1}e}".split("e")
    return f"{ours_mantissa}e{int(ours_exponent)}"


@pytest.fixture(scope="module")
def output() -> str:
    """What README's command prints, run as written (exit 0 and no traceback: what docs/checks/test_docs_examples.py
    would check of it, CI's 14 s of CPU spent once)."""
    path = os.pathsep.join([str(pathlib.Path(sys.executable).parent), os.environ.get("PATH", "")])
    done = subprocess.run(["bash", "-c", COMMAND], cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT), "PATH": path},
                          capture_output=True, text=True, timeout=1800, check=False)
    assert done.returncode == 0 and "Traceback" not in done.stderr, \
        f"{COMMAND}: exit {done.returncode}\n{done.stderr[-2000:]}"
    return done.stdout


@pytest.fixture(scope="module")
def printed(output):
    return tables(output)


def errors(rows, column, **where) -> list[float]:
    return [float(row[column]) for row in rows if all(row[key] in values for key, values in where.items())]


@pytest.mark.slow
def test_readme_bus_figures_are_the_default_output(printed):
    column = "max_c error / max(peak, road height)"
    buses = [table(printed, f"{bus}: model error") for bus in ("Half bus", "Full bus")]
    step = [e for rows in buses for e in errors(rows, column, road=("step",), **{"timestep s": ("0.001",)})]
    others = [e for rows in buses for e in errors(rows, column, road=("bump", "pothole"), **{"timestep s": ("0.001",)})]
    low, high = readme_figures(r"at 1 ms, open loop and with decoupled PD, the error is (\S+) to (\S+) of the peak "
                               r"deflection on the step")
    assert (as_quoted(min(step), low), as_quoted(max(step), high)) == (low, high)
    low, high = readme_figures(r"and (\S+) to (\S+) on the hump and the one-sided pothole")
    assert (as_quoted(min(others), low), as_quoted(max(others), high)) == (low, high)
    (floor,) = readme_figures(r"the full bus's pothole, which stops at (\S+) open loop")
    assert as_quoted(errors(buses[1], column, road=("pothole",), controller=("passive",),
                            **{"timestep s": ("0.0001",)})[0], floor) == floor
    (poles,) = readme_figures(r"The linearised MuJoCo poles equal the reference's to (\S+):")
    modes = [table(printed, f"Open-loop modes, {bus}") for bus in ("half bus", "full bus")]
    largest = max(float(row["abs difference / abs pole"]) for rows in modes for row in rows)
    assert as_quoted(largest, poles) == poles


@pytest.mark.slow
def test_readme_nonlinear_figures_are_the_default_output(printed):
    rows = table(printed, "Quarter bus, nonlinear plant")
    one_ms = errors(rows, "max error / peak", **{"timestep s": ("0.001",)})
    low, high = readme_figures(r"event-located scipy reference: (\S+) to (\S+) of the peak deflection at 1 ms")
    assert (as_quoted(min(one_ms), low), as_quoted(max(one_ms), high)) == (low, high)
    (flight,) = readme_figures(r"the passive wheel flies for (\S+) ms")
    (row,) = [r for r in rows if (r["plant"], r["controller"], r["timestep s"]) == ("tyre lift-off", "passive", "0.001")]
    airborne_ms = 1000 * float(re.search(r"\((\S+)\)", row["flights: reference (s)"]).group(1))
    assert f"{airborne_ms:.2f}" == flight


def page_figures(page: str, pattern: str) -> list[str]:
    match = re.search(pattern, " ".join((ROOT / page).read_text().split()))
    assert match, f"{page} no longer says {pattern!r}"
    return list(match.groups())


def _rounded(value: float, quoted: str) -> str:
    """``value`` to the decimals of ``quoted`` (``-0.0774``, ``35.15``)."""
    return f"{value:.{len(quoted.partition('.')[2])}f}"


@pytest.mark.slow
def test_readme_pole_table_is_the_default_output(printed):
    (readme,) = [rows for title, rows in tables(README).items() if "poles equal the reference's" in title]
    poles, frequencies = ({row["mode"]: row for row in readme}[name] for name in ("pole, rad/s", "frequency"))
    modes = {row["mode"]: row for row in table(printed, "Open-loop modes, full bus")}
    for mode in ("pitch", "roll", "heave"):
        pole = complex(modes[mode]["MuJoCo pole, rad/s"].replace(" ", ""))
        real, imaginary = re.fullmatch(r"(\S+) \+/- (\S+)j", poles[mode]).groups()
        assert (_rounded(pole.real, real), _rounded(pole.imag, imaginary)) == (real, imaginary), mode
        (hz,) = re.fullmatch(r"(\S+) Hz", frequencies[mode]).groups()
        assert _rounded(float(modes[mode]["f Hz"]), hz) == hz, mode
    hops = [row for name, row in modes.items() if name.startswith("wheel hop")]
    hop = [complex(row["MuJoCo pole, rad/s"]) for row in hops]
    wheel = next(key for key in poles if key.startswith("wheel hops"))
    low_re, high_re, low_im, high_im = re.fullmatch(r"(\S+) \.\. (\S+) \+/- (\S+) \.\. (\S+)j", poles[wheel]).groups()
    assert (_rounded(min(p.real for p in hop), low_re), _rounded(max(p.real for p in hop), high_re),
            _rounded(min(p.imag for p in hop), low_im), _rounded(max(p.imag for p in hop), high_im)) == \
        (low_re, high_re, low_im, high_im)
    low_hz, high_hz = re.fullmatch(r"(\S+)-(\S+) Hz", frequencies[wheel]).groups()
    hz = [float(row["f Hz"]) for row in hops]
    assert (_rounded(min(hz), low_hz), _rounded(max(hz), high_hz)) == (low_hz, high_hz)


@pytest.mark.slow
def test_the_docs_validation_figures_are_the_default_output(output, printed):
    # docs/model.md: the road plate's drive, as the quarter bus's "Road plate" line prints it
    held, secant, drive = page_figures("docs/model.md", r"leaves an error of (\S+) in Y1 - Y2; with the secant velocity "
                                                         r"(\S+); with this drive (\S+)\.")
    line = re.search(r"held at W\(t\), W'\(t\) (\S+); secant velocity (\S+); the simulator's drive (\S+)", output)
    assert [as_quoted(float(v), q) for v, q in zip(line.groups(), (held, secant, drive))] == [held, secant, drive]
    # docs/model.md: the quarter bus's poles, as the "Open-loop poles, MuJoCo model linearised" line prints them
    hop, body = page_figures("docs/model.md", r"differences, are (\S+ \+/- \S+j) and (\S+ \+/- \S+j) rad/s")
    printed_poles = re.search(r"Open-loop poles, MuJoCo model linearised: (.*)", output).group(1).split(", ")
    for quoted in (hop, body):
        real, imaginary = re.fullmatch(r"(\S+) \+/- (\S+)j", quoted).groups()
        assert f"{real}+{imaginary}j" in printed_poles and f"{real}-{imaginary}j" in printed_poles, quoted
    # docs/semiactive.md and docs/validation.md: rows of the nonlinear table
    rows = {row["plant"]: row for row in table(printed, "Quarter bus, nonlinear plant")}
    (semi,) = page_figures("docs/semiactive.md", r"prints the sa_skyhook row, (\S+), default and `--full`")
    assert as_quoted(float(rows["semi-active damper"]["max error / peak"]), semi) == semi
    stops, hits = page_figures("docs/validation.md", r"\(bump stops: (\S+) and (\d+) stop hits in 1 s")
    assert (as_quoted(float(rows["bump stops"]["max error / peak"]), stops), rows["bump stops"]["stop hits"]) == \
        (stops, hits)
    # docs/bus.md: the reference on the recorded road, either bus
    (recorded,) = page_figures("docs/bus.md", r"differs from the one on the exact step by (\S+) for either bus")
    differences = re.findall(r"Reference on the run's recorded W_c, W_c' .* differs by (\S+)", output)
    assert len(differences) == 2 and {as_quoted(float(d), recorded) for d in differences} == {recorded}
    # docs/bus.md: the full bus's pole table, cell by cell
    (bus_poles,) = [rows for title, rows in tables((ROOT / "docs/bus.md").read_text()).items()
                    if "python -m sim.validate --vehicle full_bus" in title]
    assert bus_poles == table(printed, "Open-loop modes, full bus")


def test_validation_md_quotes_readme():
    """docs/validation.md's table of the figures README quotes holds README's figures (which the slow
    tests compare with the output)."""
    validation = " ".join((ROOT / "docs/validation.md").read_text().split())
    for pattern in (r"of the peak deflection on the step and (\S+ to \S+) on the hump",
                    r"error is (\S+ to \S+) of the peak deflection on the step",
                    r"the full bus's pothole, which stops at (\S+) open loop",
                    r"poles equal the reference's to (\S+):",
                    r"event-located scipy reference: (\S+ to \S+) of the peak",
                    r"the passive wheel flies for (\S+ ms)"):
        (figure,) = readme_figures(pattern)
        assert f"| {figure} |" in validation, f"docs/validation.md does not quote README's {figure}"
