"""Run folders, sweep records, config and sweep files on hostile bytes: read correctly or refused
with the package's error (the CLI: exit 0 or 2 and one line on standard error)."""

from __future__ import annotations

import contextlib
import io
import json
import tempfile
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

from stlreward.cli.main import main
from stlreward.experiments.config import load_config
from stlreward.experiments.records import RESULT_FILE, load_record
from stlreward.experiments.report import read_csv
from stlreward.experiments.sweep_config import SWEEP_FILE, saved_sweep
from stlreward.studies.cartpole import CartPoleConfig
from tests.fuzz.utils import FUZZ, SMALL_FUZZ, outcome, refused

# Cheap cases (a millisecond each): a larger budget, still seconds in all.
WIDE_FUZZ = settings(FUZZ, max_examples=200)

json_values = st.recursive(
    st.one_of(
        st.none(),
        st.booleans(),
        st.integers(-5, 5),
        st.floats(allow_nan=False, allow_infinity=False),
        st.text(max_size=4),
    ),
    lambda inner: st.one_of(
        st.lists(inner, max_size=3),
        st.dictionaries(
            st.sampled_from(["spec", "result", "arm", "seed", "params", "length", "grid"]),
            inner,
            max_size=4,
        ),
    ),
    max_leaves=12,
)
RECORD = {
    "spec": {"experiment": "x", "arm": "a", "seed": 0, "params": {}},
    "result": {"length": 1.0},
}


@st.composite
def record_bytes(draw: st.DrawFn) -> bytes:
    choice = draw(st.integers(0, 3))
    if choice == 0:
        return draw(st.binary(max_size=40))
    if choice == 1:
        return json.dumps(draw(json_values)).encode()
    text = json.dumps(RECORD)
    if choice == 2:  # a cut of a real record
        return text[: draw(st.integers(0, len(text)))].encode()
    edited = json.loads(text)  # a real record with one part replaced
    part = draw(st.sampled_from(["spec", "result"]))
    edited[part] = draw(json_values)
    return json.dumps(edited).encode()


@WIDE_FUZZ
@given(record_bytes())
def test_any_result_file_is_a_record_or_refused_by_name(data):
    with tempfile.TemporaryDirectory() as folder:
        run = Path(folder)
        (run / RESULT_FILE).write_bytes(data)
        record = outcome(lambda: load_record(run))
        if refused(record):
            assert RESULT_FILE in str(record)
            return
        assert isinstance(record, dict)
        assert isinstance(record["spec"]["arm"], str)
        assert isinstance(record["result"], dict)


csv_text = st.one_of(
    st.text(alphabet='step,length0123.\n\r"ab-e ', max_size=60),
    st.binary(max_size=30).map(lambda b: b.decode("latin-1")),
    st.lists(st.lists(st.sampled_from(["1", "2.5", "", "nan", "x", '"'])), max_size=4).map(
        lambda rows: "step,length\n" + "\n".join(",".join(row) for row in rows)
    ),
)


@WIDE_FUZZ
@given(csv_text)
def test_any_log_is_read_or_refused(text):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "eval.csv"
        path.write_text(text, encoding="utf-8")
        columns = outcome(lambda: read_csv(path))
        if refused(columns):
            return
        lengths = {len(values) for values in columns.values()}
        assert len(lengths) <= 1  # every column has one value per row


@SMALL_FUZZ
@given(st.one_of(json_values.map(json.dumps), st.text(max_size=20)))
def test_any_sweep_record_is_rebuilt_or_refused(text):
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        (root / SWEEP_FILE).write_text(text)
        outcome(lambda: saved_sweep(root))


toml_lines = st.lists(
    st.one_of(
        st.sampled_from(
            [
                "[learner]",
                "[shaping]",
                "[evaluation]",
                "seeds = 2",
                "gamma = 1.5",
                "gamma = 0.9",
                "learning_rate = 0",
                "partial_length = 0",
                'semantics = "classical"',
                'spec = "G(x <"',
                "scales = { zzz = 1.0 }",
                'arms = ["vanilla", "bhnr_scaled"]',
                "steps = -1",
                "x = [1, ",
                "exploration_final_eps = 2.0",
            ]
        ),
        st.text(max_size=10),
    ),
    max_size=5,
)


@WIDE_FUZZ
@given(toml_lines)
def test_any_config_file_loads_or_is_refused(lines):
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "config.toml"
        path.write_text("\n".join(lines))
        config = outcome(lambda: load_config(CartPoleConfig, path))
        if not refused(config):
            assert isinstance(config, CartPoleConfig)


def _cli(args: list[str]) -> tuple[int, list[str]]:
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(io.StringIO()):
        status = main(args)
    return status, stderr.getvalue().splitlines()


@SMALL_FUZZ
@given(toml_lines, st.sampled_from(["cartpole", "random-cartpole", "nope", "no.module:X"]))
def test_sweep_dry_run_exits_0_or_2_with_one_line(lines, experiment):
    import tests.experiments.test_case_registry  # noqa: F401  (registers random-cartpole)

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "sweep.toml"
        path.write_text(f'experiment = "{experiment}"\n[base]\n' + "\n".join(lines))
        status, errors = _cli(["sweep", str(path), "--dry-run"])
    assert status in (0, 2)
    if status == 2:
        assert len(errors) == 1
        assert errors[0].startswith("stlreward: error: ")
        assert "an unexpected error" not in errors[0]  # the package's error, not a defect


@SMALL_FUZZ
@given(record_bytes(), st.one_of(json_values.map(json.dumps), st.text(max_size=10)))
def test_summary_of_any_folder_exits_0_or_2_with_one_line(record, sweep):
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        (root / SWEEP_FILE).write_text(sweep)
        (root / "run").mkdir()
        (root / "run" / RESULT_FILE).write_bytes(record)
        status, errors = _cli(["summary", str(root)])
    assert status in (0, 2)
    if status == 2:
        assert len(errors) == 1
        assert errors[0].startswith("stlreward: error: ")
        assert "an unexpected error" not in errors[0]  # the package's error, not a defect
