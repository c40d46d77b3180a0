"""CSV traces and experiment configs: read correctly, or refused with an STLError (CLI: exit 2
and one line on standard error)."""

from __future__ import annotations

import csv
import io
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from stlreward.cli.main import main
from stlreward.cli.traces import read_trace
from stlreward.experiments.config import from_mapping
from stlreward.studies.cartpole import CartPoleConfig
from stlreward.studies.quadrotor import QuadrotorConfig
from tests.fuzz.utils import FUZZ, SMALL_FUZZ, outcome, refused

names = st.sampled_from(
    ["x", "y", "time", "t", "pos[0]", "pos[1]", "pos[3]", "", " x", "x y", "é", "1a", "x"]
)
cells = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["", "nan", "inf", "-inf", "1e400", "0x1", "1,5", "abc", " 2 ", "\x00", "１"]),
)


@st.composite
def csv_bytes(draw: st.DrawFn) -> bytes:
    header = draw(st.lists(names, min_size=1, max_size=4))
    width = len(header)
    rows = draw(
        st.lists(st.lists(cells, min_size=max(width - 1, 0), max_size=width + 1), max_size=5)
    )
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(header)
    writer.writerows(rows)
    data = buffer.getvalue().encode()
    if draw(st.booleans()):
        data = draw(st.sampled_from([b"\xef\xbb\xbf", b"\xff\xfe", b"", b"\x80"])) + data
    return data


def _write(data: bytes) -> Path:
    handle = tempfile.NamedTemporaryFile("wb", suffix=".csv", delete=False)
    with handle:
        handle.write(data)
    return Path(handle.name)


@FUZZ
@given(csv_bytes())
def test_random_csv_traces_are_read_or_refused(data):
    path = _write(data)
    try:
        trace = outcome(lambda: read_trace(path))
        if refused(trace):
            return
        # Accepted: each signal holds the numbers of its column, read back independently.
        rows = list(csv.reader(io.StringIO(data.decode("utf-8-sig"))))
        header = [name.strip() for name in rows[0]]
        body = [row for row in rows[1:] if any(cell.strip() for cell in row)]
        for name, values in trace.signals.items():
            if name in header:
                column = header.index(name)
                np.testing.assert_array_equal(values, [float(row[column]) for row in body])
    finally:
        path.unlink()


@SMALL_FUZZ
@given(csv_bytes(), st.sampled_from(["G(x < 1)", "F(norm(pos) > 0)", "x >", "G(t < 2)"]))
def test_the_cli_exits_0_or_2_with_one_line(data, spec):
    path = _write(data)
    stderr = io.StringIO()
    try:
        import contextlib

        with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(io.StringIO()):
            status = main(["robustness", spec, str(path)])
    finally:
        path.unlink()
    assert status in (0, 2)
    if status == 2:
        lines = stderr.getvalue().splitlines()
        assert len(lines) == 1
        assert lines[0].startswith("stlreward: error: ")
        assert "an unexpected error" not in lines[0]  # the package's error, not a defect


values = st.one_of(
    st.integers(-10, 10**6),
    st.floats(allow_nan=True),
    st.text(max_size=4),
    st.booleans(),
    st.none(),
    st.lists(st.integers(-5, 64), max_size=3),
    st.dictionaries(st.sampled_from(["gamma", "x"]), st.integers(), max_size=1),
)
sections = {
    "learner": [
        "gamma",
        "learning_rate",
        "buffer_size",
        "net_arch",
        "batch_size",
        "n_steps",
        "lerning_rate",
    ],
    "shaping": ["spec", "semantics", "partial_length", "terminal_reward", "scale"],
    "evaluation": ["episodes", "every", "seed"],
}


@st.composite
def configs(draw: st.DrawFn) -> dict[str, object]:
    top = st.sampled_from(["seeds", "steps", "workers", "arms", "colour"])
    data: dict[str, object] = draw(st.dictionaries(top, values, max_size=2))
    for section, keys in sections.items():
        if draw(st.booleans()):
            data[section] = draw(st.dictionaries(st.sampled_from(keys), values, max_size=2))
    return data


@FUZZ
@given(st.sampled_from([CartPoleConfig, QuadrotorConfig]), configs())
def test_random_configs_build_or_are_refused(cls, data):
    config = outcome(lambda: from_mapping(cls, data))
    if refused(config):
        return
    assert isinstance(config, cls)
    for key, value in data.items():  # accepted values are kept, not replaced by defaults
        if not isinstance(value, dict):
            kept = getattr(config, key)
            assert kept == (tuple(value) if isinstance(value, list) else value)
