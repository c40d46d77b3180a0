"""The experiment runner: parallel, resumable, atomic, and failures recorded."""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from stlreward.experiments.batches import group_runs, in_batches
from stlreward.experiments.checkpoint import BatchCheckpoint
from stlreward.experiments.records import (
    FAILED_FILE,
    RESULT_FILE,
    ExperimentError,
    RunContext,
    RunSpec,
)
from stlreward.experiments.runner import run_all

FUNCTION = "tests.experiments.test_runner:square"


def square(spec: RunSpec, context: RunContext) -> dict:
    """A run function importable by worker processes."""
    (context.dir / "log.csv").write_text("step\n1\n")
    context.progress(1, 1)
    if spec.params.get("fail") == spec.seed:
        raise RuntimeError(f"seed {spec.seed} fails")
    time.sleep(spec.params.get("sleep", 0.0))
    return {"value": spec.seed**2}


def torch_threads(spec: RunSpec, context: RunContext) -> dict:
    """A run function that reports how many threads torch gives it."""
    import torch

    return {"threads": torch.get_num_threads()}


def specs(n: int, **params) -> list[RunSpec]:
    return [RunSpec("test", "arm", seed, params) for seed in range(n)]


def test_runs_every_spec_and_writes_its_folder(tmp_path: Path) -> None:
    records = run_all(specs(3), square, tmp_path, quiet=True)
    assert sorted(r["result"]["value"] for r in records) == [0, 1, 4]
    for seed in range(3):
        run_dir = tmp_path / f"arm__seed{seed}"
        record = json.loads((run_dir / RESULT_FILE).read_text())
        assert record["spec"]["seed"] == seed
        assert (run_dir / "log.csv").exists()


def test_parallel_workers_give_the_same_records(tmp_path: Path) -> None:
    serial = run_all(specs(4), square, tmp_path / "a", quiet=True)
    parallel = run_all(specs(4), FUNCTION, tmp_path / "b", workers=2, quiet=True)
    key = lambda r: r["spec"]["seed"]  # noqa: E731
    assert [r["result"] for r in sorted(serial, key=key)] == [
        r["result"] for r in sorted(parallel, key=key)
    ]


@pytest.mark.parametrize("workers", [1, 2])
def test_every_run_has_one_torch_thread_and_the_caller_keeps_its_own(
    tmp_path: Path, workers: int
) -> None:
    """In a pool worker and in this process alike: with torch's default of one thread per
    core, two experiments side by side each kept two threads busy on 2 cores."""
    torch = pytest.importorskip("torch")
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        records = run_all(
            specs(2),
            "tests.experiments.test_runner:torch_threads",
            tmp_path,
            workers=workers,
            quiet=True,
        )
        assert [record["result"]["threads"] for record in records] == [1, 1]
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)


def test_finished_runs_are_not_redone(tmp_path: Path) -> None:
    run_all(specs(2), square, tmp_path, quiet=True)
    calls = []

    def spy(spec: RunSpec, context: RunContext) -> dict:
        calls.append(spec.seed)
        return square(spec, context)

    records = run_all(specs(3), spy, tmp_path, quiet=True)
    assert calls == [2]
    assert len(records) == 3


def test_a_failure_is_recorded_and_retried_next_time(tmp_path: Path) -> None:
    records = run_all(specs(3, fail=1), square, tmp_path, quiet=True)
    assert sorted(r["spec"]["seed"] for r in records) == [0, 2]
    failed = json.loads((tmp_path / "arm__seed1" / FAILED_FILE).read_text())
    assert "RuntimeError: seed 1 fails" in failed["error"]
    assert "Traceback" in failed["traceback"]
    # the next start retries the failed run only (same settings, so same folder names)
    calls = []

    def once_fixed(spec: RunSpec, context: RunContext) -> dict:
        calls.append(spec.seed)
        return {"value": spec.seed**2}

    assert len(run_all(specs(3, fail=1), once_fixed, tmp_path, quiet=True)) == 3
    assert calls == [1]


def test_other_settings_in_the_same_folder_are_refused(tmp_path: Path) -> None:
    run_all(specs(1, lr=1), square, tmp_path, quiet=True)
    with pytest.raises(ExperimentError, match="other settings"):
        run_all(specs(1, lr=2), square, tmp_path, quiet=True)


def test_duplicate_run_names_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ExperimentError, match="share the folder name"):
        run_all(
            [RunSpec("e", "a", 0), RunSpec("e", "a", 0, {"x": 1})], square, tmp_path, quiet=True
        )


def test_killed_midway_then_resumed_finishes_without_duplicates(tmp_path: Path) -> None:
    """Kill the driver (SIGKILL, workers included) midway, start again: every run once."""
    script = textwrap.dedent(
        f"""
        import sys
        sys.path.insert(0, {str(Path(__file__).resolve().parents[2])!r})
        from stlreward.experiments.runner import run_all
        from tests.experiments.test_runner import specs
        run_all(specs(6, sleep=0.6), "{FUNCTION}", {str(tmp_path)!r}, workers=2)
        """
    )
    driver = subprocess.Popen(
        [sys.executable, "-c", script], stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    deadline = time.time() + 60
    while len(list(tmp_path.glob(f"*/{RESULT_FILE}"))) < 2 and time.time() < deadline:
        time.sleep(0.1)
    os.killpg(driver.pid, signal.SIGKILL)
    driver.wait()
    finished_before = len(list(tmp_path.glob(f"*/{RESULT_FILE}")))
    assert 2 <= finished_before < 6
    records = run_all(specs(6, sleep=0.6), FUNCTION, tmp_path, workers=2, quiet=True)
    seeds = sorted(r["spec"]["seed"] for r in records)
    assert seeds == list(range(6))
    assert len(list(tmp_path.glob(f"*/{RESULT_FILE}"))) == 6
    assert not list(tmp_path.glob("*/.*.tmp"))


def test_workers_of_a_killed_driver_exit(tmp_path: Path) -> None:
    """Killing only the driver leaves no orphan worker that could write into a resumed run."""
    script = textwrap.dedent(
        f"""
        import sys
        sys.path.insert(0, {str(Path(__file__).resolve().parents[2])!r})
        from stlreward.experiments.runner import run_all
        from tests.experiments.test_runner import specs
        run_all(specs(4, sleep=30), "{FUNCTION}", {str(tmp_path)!r}, workers=2)
        """
    )
    driver = subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    while len(list(tmp_path.glob("*/status.json"))) < 2 and time.time() < deadline:
        time.sleep(0.1)
    children = subprocess.run(
        ["pgrep", "-P", str(driver.pid)], capture_output=True, text=True
    ).stdout.split()
    assert children
    driver.kill()
    driver.wait()
    time.sleep(3.0)
    assert not [pid for pid in children if running(pid)]


def running(pid: str) -> bool:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return False
    return "State:\tZ" not in status  # a zombie has exited


def _ids(batches: list[list[RunSpec]]) -> list[list[str]]:
    return [[spec.run_id for spec in batch] for batch in batches]


def test_batches_group_seeds_and_deal_arms_then_seeds_to_idle_workers() -> None:
    todo = [
        RunSpec("t", arm, seed, {"p": p})
        for p in (1, 2)
        for arm in ("a", "b", "c")
        for seed in (0, 1)
    ]

    @in_batches(lambda spec: spec.arm != "c")
    def by_seed(specs, contexts):
        raise AssertionError("not run")

    batches = group_runs(by_seed, todo[:6])
    assert _ids(batches) == [
        ["a__seed0", "a__seed1"],
        ["b__seed0", "b__seed1"],
        ["c__seed0"],
        ["c__seed1"],
    ]

    # fewer batches than workers: seeds dealt round-robin, each seed's runs kept together
    many_seeds = [RunSpec("t", arm, seed, {}) for arm in ("a", "b") for seed in range(5)]
    assert _ids(group_runs(by_seed, many_seeds[:5], parallel=2)) == [
        ["a__seed0", "a__seed2", "a__seed4"],
        ["a__seed1", "a__seed3"],
    ]
    assert [len(b) for b in group_runs(by_seed, many_seeds, parallel=3)] == [5, 5]  # 2 arms
    assert [len(b) for b in group_runs(by_seed, many_seeds, parallel=4)] == [3, 2, 3, 2]

    @in_batches(lambda spec: True, across_arms=True)
    def across(specs, contexts):
        raise AssertionError("not run")

    one = group_runs(across, todo[:6])  # one config: every arm and seed in one batch
    assert _ids(one) == [["a__seed0", "a__seed1", "b__seed0", "b__seed1", "c__seed0", "c__seed1"]]
    dealt = group_runs(across, todo[:6], parallel=2)  # whole arms, round-robin
    assert _ids(dealt) == [
        ["a__seed0", "a__seed1", "c__seed0", "c__seed1"],
        ["b__seed0", "b__seed1"],
    ]
    assert [len(b) for b in group_runs(across, todo, parallel=2)] == [6, 6]  # two configs
    assert len(group_runs(across, todo, parallel=6)) == 6  # an arm per batch
    assert len(group_runs(across, todo, parallel=99)) == 12  # then a seed per batch at most
    assert sorted(s.run_id for b in group_runs(across, todo, 4) for s in b) == sorted(
        s.run_id for s in todo
    )


@in_batches(lambda spec: True)
def count_in_checkpoints(specs: list[RunSpec], contexts: list[RunContext]) -> list[dict]:
    """Counts to 3 in a checkpointed batch; fails at 2 where ``params["fail"]`` (once)."""
    checkpoint = BatchCheckpoint(contexts, every_s=0.0)
    state = checkpoint.load() or {"count": 0, "starts": 0}
    state["starts"] += 1
    while state["count"] < 3:
        checkpoint.save(state)
        if state["count"] == 2 and specs[0].params.get("fail") and state["starts"] == 1:
            raise RuntimeError("killed")
        state["count"] += 1
    checkpoint.remove()
    return [{"count": state["count"], "starts": state["starts"]} for _ in specs]


def test_a_checkpointed_batch_continues_and_serves_only_its_own_runs(tmp_path: Path) -> None:
    runs = specs(2, fail=True)
    assert run_all(runs, count_in_checkpoints, tmp_path, quiet=True) == []
    marked = tmp_path / runs[1].run_id
    assert (marked / FAILED_FILE).exists()
    assert (marked / "checkpoint.json").exists()
    (tmp_path / runs[0].run_id / ".checkpoint.pkl.123.tmp").write_bytes(b"half")  # killed mid-save
    stream = io.StringIO()
    records = run_all(runs, count_in_checkpoints, tmp_path, stream=stream)
    assert "2 of 2 runs to do" in stream.getvalue()
    assert "2 of them from a checkpoint" in stream.getvalue()
    assert [r["result"] for r in records] == [{"count": 3, "starts": 2}] * 2  # it continued
    assert not list(tmp_path.glob("*/.checkpoint.pkl.*"))
    assert not list(tmp_path.glob("*/checkpoint.*"))

    # a checkpoint of two runs is no checkpoint of one of them: that batch starts afresh
    other = tmp_path / "other"
    assert run_all(runs, count_in_checkpoints, other, quiet=True) == []
    (other / runs[1].run_id / "log.csv").write_text("left over")
    # started afresh, it fails again at 2 (a batch that continued would finish)
    assert run_all(runs[1:], count_in_checkpoints, other, quiet=True) == []
    assert not (other / runs[1].run_id / "log.csv").exists()  # its folder was cleared

    # the same run with other settings does not keep the folder of the checkpointed one
    changed = [RunSpec(s.experiment, s.arm, s.seed, {"fail": False}) for s in runs]
    contexts = [RunContext(s, other / s.run_id) for s in runs]
    BatchCheckpoint(contexts).save({"count": 2, "starts": 1})
    records = run_all(changed, count_in_checkpoints, other, quiet=True)
    assert [r["result"] for r in records] == [{"count": 3, "starts": 1}] * 2
