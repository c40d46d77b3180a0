"""Every error of the command line is one line on standard error and exit status 2."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import pytest

from stlreward.cli import main as cli
from stlreward.cli.main import main


def _run(*args: str) -> tuple[int, str, list[str]]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main(list(args))
        except SystemExit as exit_:  # argparse's --help
            status = int(exit_.code or 0)
    return status, out.getvalue(), err.getvalue().splitlines()


@pytest.fixture
def vector_trace(tmp_path: Path) -> Path:
    path = tmp_path / "v.csv"
    path.write_text("time,pos[0],pos[1]\n0,1,2\n0.1,2,3\n")
    return path


def test_a_vector_signal_used_as_a_scalar_is_one_line(vector_trace):
    status, _, lines = _run("robustness", "pos > 1", str(vector_trace))
    assert status == 2
    assert lines == [
        f"stlreward: error: signal 'pos' is a vector in {vector_trace} (columns pos[0], "
        "pos[1], ...), but the spec uses it as a scalar: write norm(pos) or pos[i]"
    ]
    status, out, _ = _run("robustness", "norm(pos) > 1", str(vector_trace))
    assert status == 0
    assert out.splitlines()[1].startswith("0,0,")


def test_a_plot_file_of_an_unknown_format_is_refused_before_any_work(vector_trace, tmp_path):
    status, out, lines = _run("robustness", "norm(pos) > 1", str(vector_trace), "--plot", "a.txt")
    assert status == 2
    assert out == ""
    assert len(lines) == 1
    assert "'txt' is not one matplotlib writes" in lines[0]
    png = tmp_path / "a.png"
    assert _run("robustness", "norm(pos) > 1", str(vector_trace), "--plot", str(png))[0] == 0
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_summary_help_prints_a_single_percent_sign():
    status, out, _ = _run("summary", "--help")
    assert status == 0
    assert "95% CI" in out
    assert "%%" not in out


def test_an_unexpected_exception_is_still_one_line(monkeypatch, vector_trace):
    def broken(args):
        raise KeyError("a defect")

    monkeypatch.delenv("STLREWARD_TRACEBACK", raising=False)
    build = cli.build_parser

    def patched():
        parser = build()
        commands = parser._subparsers._group_actions[0]  # type: ignore[union-attr]
        commands.choices["robustness"].set_defaults(handler=broken)
        return parser

    monkeypatch.setattr(cli, "build_parser", patched)
    status, _, lines = _run("robustness", "x > 1", str(vector_trace))
    assert status == 2
    assert len(lines) == 1
    assert lines[0].startswith("stlreward: error: KeyError: 'a defect'")
    monkeypatch.setenv("STLREWARD_TRACEBACK", "1")
    with pytest.raises(KeyError):
        main(["robustness", "x > 1", str(vector_trace)])
