"""The command line, called in-process and once through the installed console script."""

from __future__ import annotations

import csv
import io
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import stlreward as sr
from stlreward.cli.main import main

SPEC = "always((x < 0.5) and eventually[0:2](y > 0.1))"


def write_csv(path: Path, header: list[str], rows: list[list[float]]) -> Path:
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows(rows)
    return path


def parse_output(text: str) -> np.ndarray:
    rows = list(csv.reader(io.StringIO(text)))
    assert rows[0] == ["step", "time", "robustness"]
    return np.array([float(row[2]) for row in rows[1:]])


@pytest.fixture
def trace(tmp_path: Path) -> tuple[Path, dict[str, np.ndarray]]:
    rng = np.random.default_rng(0)
    signals = {"x": rng.random(12), "y": rng.random(12)}
    path = write_csv(
        tmp_path / "trace.csv", ["x", "y"], np.column_stack([signals["x"], signals["y"]]).tolist()
    )
    return path, signals


def test_robustness_prints_every_step(trace, capsys) -> None:
    path, signals = trace
    assert main(["robustness", SPEC, str(path)]) == 0
    np.testing.assert_array_equal(
        parse_output(capsys.readouterr().out), sr.robustness(SPEC, signals)
    )


def test_semantics_dt_and_time_column(tmp_path: Path, capsys) -> None:
    time = np.arange(6) * 0.5
    x = np.array([0.0, 1.0, 0.0, 0.0, 1.0, 0.0])
    path = write_csv(tmp_path / "t.csv", ["time", "x"], np.column_stack([time, x]).tolist())
    assert main(["robustness", "F[0,1](x > 0.5)", str(path), "--semantics", "filtering"]) == 0
    # dt = 0.5 from the time column, so [0, 1] covers three steps
    expected = sr.robustness("F[0,1](x > 0.5)", {"x": x}, "filtering", dt=0.5)
    out = capsys.readouterr().out
    np.testing.assert_array_equal(parse_output(out), expected)
    assert out.splitlines()[2].split(",")[1] == "0.5"


def test_vector_columns(tmp_path: Path, capsys) -> None:
    path = write_csv(tmp_path / "v.csv", ["pos[0]", "pos[1]"], [[3.0, 4.0], [0.0, 0.0]])
    assert main(["robustness", "norm(pos) <= 1", str(path)]) == 0
    np.testing.assert_array_equal(parse_output(capsys.readouterr().out), [-4.0, 1.0])


def test_smooth_with_temperature_and_output_file(trace, tmp_path: Path) -> None:
    path, signals = trace
    out = tmp_path / "rho.csv"
    assert (
        main(
            [
                "robustness",
                SPEC,
                str(path),
                "--semantics",
                "smooth",
                "--temperature",
                "0.1",
                "-o",
                str(out),
            ]
        )
        == 0
    )
    np.testing.assert_allclose(
        parse_output(out.read_text()), sr.robustness(SPEC, signals, sr.Smooth(0.1))
    )


def test_plot_writes_a_png(trace, tmp_path: Path) -> None:
    path, _ = trace
    png = tmp_path / "rho.png"
    assert (
        main(["robustness", SPEC, str(path), "--plot", str(png), "-o", str(tmp_path / "o.csv")])
        == 0
    )
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["robustness", "always((x < 0.5)", "{trace}"], "expected ')' to close"),
        (["robustness", "z > 0", "{trace}"], "signal 'z', which was not given"),
        (["robustness", "x > 0", "{missing}"], "No such file"),
        (["robustness", "x > 0", "{bad}"], "line 3, column 'x': 'oops' is not a number"),
        (
            ["robustness", "x > 0", "{trace}", "--temperature", "2"],
            "--temperature applies to --semantics smooth",
        ),
    ],
)
def test_errors_are_one_clear_line_and_exit_2(args, message, trace, tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("x\n1\noops\n")
    paths = {"trace": str(trace[0]), "missing": str(tmp_path / "nope.csv"), "bad": str(bad)}
    assert main([arg.format(**paths) for arg in args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("stlreward: error: ")
    assert message in err
    assert "Traceback" not in err


def test_parse_error_is_one_line_with_its_column(trace, capsys) -> None:
    assert main(["robustness", "x > 0 and", str(trace[0])]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1
    assert "(column 10) in 'x > 0 and'" in err[0]


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"x,y\n1,2\n3\n", "line 3: 1 values for 2 columns"),
        (b"x,x\n1,2\n", "header column 2 repeats the name 'x'"),
        (b"x,\n1,2\n", "header column 2 is ''"),
        (b"x\n\xff\xfe\n", "is not UTF-8 text"),
        (b"x\n1\x00\n", "line 2, column 'x'"),
        (b"", "is empty"),
        (b"x\n", "has a header but no samples"),
        (b"time,x\n0,1\n1,2\n3,3\n", "not uniformly sampled"),
    ],
)
def test_bad_traces_are_one_line_errors(tmp_path: Path, capsys, content, message) -> None:
    path = tmp_path / "bad.csv"
    path.write_bytes(content)
    assert main(["robustness", "G(x > 0)", str(path)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1
    assert err[0].startswith("stlreward: error: ")
    assert message in err[0]


@pytest.mark.parametrize(
    "args",
    [
        ["robustness"],
        ["robustness", "x > 0", "a.csv", "--dt", "fast"],
        ["nope"],
        ["experiment", "pendulum"],
        ["robustness", "x > 0", "a.csv", "--semantics", "fuzzy"],
    ],
)
def test_usage_errors_are_one_line_and_exit_2(args, capsys) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(args)
    assert exit_.value.code == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1
    assert "error:" in err[0]
    assert "--help" in err[0]


def test_a_byte_order_mark_is_not_part_of_the_first_name(tmp_path: Path, capsys) -> None:
    path = tmp_path / "bom.csv"
    path.write_bytes("x,y\n0.25,1\n".encode("utf-8-sig"))
    assert main(["robustness", "x < 1", str(path)]) == 0
    np.testing.assert_array_equal(parse_output(capsys.readouterr().out), [0.75])


def test_the_time_column_is_time_else_t_and_can_be_named(tmp_path: Path, capsys) -> None:
    path = write_csv(tmp_path / "t.csv", ["t", "x"], [[10.0, 0.0], [10.5, 1.0]])
    assert main(["robustness", "x < 2", str(path)]) == 0
    rows = capsys.readouterr().out.splitlines()
    assert [row.split(",")[1] for row in rows[1:]] == ["10", "10.5"]
    # '' reads 't' as a signal; a named time column must exist.
    assert main(["robustness", "t > 0", str(path), "--time-column", ""]) == 0
    np.testing.assert_array_equal(parse_output(capsys.readouterr().out), [10.0, 10.5])
    assert main(["robustness", "x < 2", str(path), "--time-column", "clock"]) == 2
    assert "no time column 'clock'" in capsys.readouterr().err


def test_the_plot_time_axis_is_the_time_column(tmp_path: Path, monkeypatch) -> None:
    from matplotlib.figure import Figure

    drawn = []
    monkeypatch.setattr(
        Figure,
        "savefig",
        lambda fig, *a, **k: drawn.append(
            [line.get_xdata().tolist() for axis in fig.axes for line in axis.lines[:1]]
        ),
    )
    path = write_csv(tmp_path / "t.csv", ["time", "x"], [[10.0, 0.0], [10.5, 1.0], [11.0, 0.0]])
    assert (
        main(
            [
                "robustness",
                "x < 2",
                str(path),
                "--plot",
                str(tmp_path / "p.png"),
                "-o",
                str(tmp_path / "o.csv"),
            ]
        )
        == 0
    )
    signals_axis, robustness_axis = drawn[0][0], drawn[0][1]
    assert signals_axis == [10.0, 10.5, 11.0]
    assert robustness_axis == [10.0, 10.5, 11.0]


def test_experiment_help_prints_a_plain_percent(capsys) -> None:
    with pytest.raises(SystemExit):
        main(["experiment", "--help"])
    out = capsys.readouterr().out
    assert "95% confidence" in out
    assert "%%" not in out


def test_console_script(trace) -> None:
    exe = shutil.which("stlreward") or str(Path(sys.executable).parent / "stlreward")
    result = subprocess.run(
        [exe, "robustness", SPEC, str(trace[0])], capture_output=True, text=True, check=True
    )
    np.testing.assert_array_equal(parse_output(result.stdout), sr.robustness(SPEC, trace[1]))


def test_demo_writes_its_figures(tmp_path: Path, capsys) -> None:
    assert main(["demo", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "F(G[0,1](x >= 0))    classical ρ = -0.7071" in out
    assert "drifting (pole only)" in out
    assert "centring (full state)" in out
    for name in ("example1.png", "cartpole.png"):
        assert (tmp_path / name).read_bytes()[:4] == b"\x89PNG"


def test_explain_writes_every_subformula_as_a_column(trace, capsys) -> None:
    path, signals = trace
    assert main(["robustness", SPEC, str(path), "--explain", "--semantics", "filtering"]) == 0
    rows = list(csv.reader(io.StringIO(capsys.readouterr().out)))
    why = sr.explain(SPEC, signals, "filtering")
    assert rows[0] == ["step", "time", *why.traces()]
    assert rows[0][2:] == [
        SPEC,
        "(x < 0.5) and eventually[0:2](y > 0.1)",
        "x < 0.5",
        "eventually[0:2](y > 0.1)",
        "y > 0.1",
    ]
    for column, text in enumerate(rows[0][2:], start=2):
        np.testing.assert_array_equal(
            [float(row[column]) for row in rows[1:]], sr.robustness(text, signals, "filtering")
        )


def test_explain_plots_one_panel_per_subformula(trace, tmp_path: Path, monkeypatch) -> None:
    from matplotlib.figure import Figure

    titles = []
    monkeypatch.setattr(
        Figure,
        "savefig",
        lambda fig, *a, **k: titles.append([axis.get_title(loc="left") for axis in fig.axes]),
    )
    path, signals = trace
    assert (
        main(
            [
                "robustness",
                SPEC,
                str(path),
                "--explain",
                "--plot",
                str(tmp_path / "p.png"),
                "-o",
                str(tmp_path / "o.csv"),
            ]
        )
        == 0
    )
    assert titles == [["", *sr.explain(SPEC, signals).traces()]]
