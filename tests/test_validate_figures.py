"""README's validation figures against what ``python -m sim.validate`` prints by default.

Each figure README quotes is found by the words around it and compared, to the digits README
gives, with the rows of the default's tables that it covers: a figure that drifts from the
command's output, or a sentence that loses its figure, fails here.
"""

import contextlib
import io
import pathlib
import re

import pytest

from sim import validate

README = (pathlib.Path(__file__).parents[1] / "README.md").read_text()


def tables(text: str) -> dict[str, list[dict[str, str]]]:
    """The markdown tables of ``text``, each under the first words of the line above it, as rows of
    header -> cell."""
    found, title, lines = {}, None, text.splitlines()
    for i, line in enumerate(lines):
        if not line.startswith("|"):
            continue
        if i == 0 or not lines[i - 1].startswith("|"):
            title, header = lines[i - 1], [cell.strip() for cell in line.strip("|").split("|")]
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
def printed():
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert validate.main(["--quiet"]) == 0
    return tables(out.getvalue())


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
