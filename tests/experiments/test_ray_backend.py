"""The Ray backend on a real local Ray instance (2 CPUs): same results as the local backend,
lost workers retried or recorded, a killed driver resumed. Skipped only where Ray is not
installed (the ``test`` extra installs it)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import pytest

from stlreward.errors import DependencyNotInstalled
from stlreward.experiments.backends import LocalBackend
from stlreward.experiments.records import FAILED_FILE, RESULT_FILE, ExperimentError
from stlreward.experiments.sweep import run_sweep, sweep_from_mapping
from tests.experiments.test_sweep import ROOT, finished, tiny

# the Ray backend starts Ray instances (seconds each): the slow tier
pytestmark = pytest.mark.slow

FOUR_CELLS = {"rate": [1, 2], "learner.width": [2, 3]}


@pytest.fixture(scope="module")
def ray() -> Iterator[ModuleType]:
    """A local Ray instance of 2 CPUs for the module's tests, shut down after them."""
    ray = pytest.importorskip("ray", reason="Ray is not installed: pip install 'stlreward[ray]'")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def files(run_dir: Path) -> dict[str, bytes]:
    """A run folder's files but its record, by path."""
    return {
        path.relative_to(run_dir).as_posix(): path.read_bytes()
        for path in sorted(run_dir.rglob("*"))
        if path.is_file() and path.name != RESULT_FILE
    }


def test_without_ray_the_backend_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now raises ImportError
    with pytest.raises(DependencyNotInstalled, match=r"pip install 'stlreward\[ray\]'"):
        sweep_from_mapping(tiny({})).backend("ray")


def test_workers_are_a_setting_of_the_local_backend() -> None:
    pytest.importorskip("ray", reason="Ray is not installed: pip install 'stlreward[ray]'")
    with pytest.raises(ExperimentError, match="workers applies to the local backend"):
        sweep_from_mapping(tiny({})).backend("ray", workers=2)


def test_a_sweep_on_ray_equals_the_same_sweep_on_local_processes(
    ray: ModuleType, tmp_path: Path
) -> None:
    sweep = sweep_from_mapping(tiny(FOUR_CELLS, seeds=1))
    local = run_sweep(sweep, tmp_path / "local", backend=LocalBackend(1), quiet=True)
    on_ray = run_sweep(sweep, tmp_path / "ray", backend=sweep.backend("ray"), quiet=True)
    assert len(on_ray) == len(local) == 4 * 2

    def by_id(records: list[dict]) -> dict[str, dict]:
        return {f"{r['spec']['arm']}__{r['spec']['tag']}": r for r in records}

    local_records, ray_records = by_id(local), by_id(on_ray)
    assert local_records.keys() == ray_records.keys()
    for key, record in local_records.items():
        assert ray_records[key]["spec"] == record["spec"]
        assert ray_records[key]["result"] == record["result"]
    ids = finished(tmp_path / "local")
    assert finished(tmp_path / "ray") == ids
    for run_id in ids:  # the same files, returned through Ray and written by the driver
        assert files(tmp_path / "ray" / run_id) == files(tmp_path / "local" / run_id)
        saved = json.loads((tmp_path / "ray" / run_id / RESULT_FILE).read_text())
        assert saved["result"] == ray_records[run_id.rsplit("__seed", 1)[0]]["result"]


def test_a_run_whose_worker_dies_is_retried(ray: ModuleType, tmp_path: Path) -> None:
    markers = tmp_path / "markers"
    markers.mkdir()
    sweep = sweep_from_mapping(
        {**tiny({"rate": [1, 2]}, flaky=str(markers), flaky_exit=True), "max_retries": 1}
    )
    records = run_sweep(sweep, tmp_path / "out", backend=sweep.backend("ray"), quiet=True)
    assert len(records) == 8
    assert len(list(markers.iterdir())) == 4  # each seed-0 run lost its worker once


def test_a_run_whose_worker_dies_too_often_fails_alone_and_is_retried_next_start(
    ray: ModuleType, tmp_path: Path
) -> None:
    markers = tmp_path / "markers"
    markers.mkdir()
    sweep = sweep_from_mapping(
        {**tiny({"rate": [1]}, flaky=str(markers), flaky_exit=True), "max_retries": 0}
    )
    out = tmp_path / "out"
    records = run_sweep(sweep, out, backend=sweep.backend("ray"), quiet=True)
    assert sorted(r["spec"]["seed"] for r in records) == [1, 1]  # the others finished
    failed = json.loads((out / "plain__rate=1.0__seed0" / FAILED_FILE).read_text())
    assert "its Ray task failed after 0 retries: WorkerCrashedError" in failed["error"]
    assert len(run_sweep(sweep, out, backend=sweep.backend("ray"), quiet=True)) == 4
    assert len(finished(out)) == 4


def test_a_killed_ray_driver_resumes_without_losing_or_duplicating_runs(
    ray: ModuleType, tmp_path: Path
) -> None:
    """SIGKILL a driver connected to the cluster midway; a new driver finishes the sweep."""
    data = tiny(FOUR_CELLS, seeds=1, sleep=0.4)
    address = ray.get_runtime_context().gcs_address
    script = textwrap.dedent(
        f"""
        import sys
        sys.path.insert(0, {str(ROOT)!r})
        from stlreward.experiments.sweep import run_sweep, sweep_from_mapping
        sweep = sweep_from_mapping({data!r})
        run_sweep(sweep, {str(tmp_path)!r}, backend=sweep.backend("ray", address={address!r}))
        """
    )
    driver = subprocess.Popen(
        [sys.executable, "-c", script],
        stderr=subprocess.DEVNULL,
        start_new_session=True,
        cwd=ROOT,
    )
    # a generous wait: on a loaded machine the driver takes long to import and connect, and the
    # loop ends as soon as two runs are finished
    deadline = time.time() + 300
    while len(finished(tmp_path)) < 2 and time.time() < deadline:
        time.sleep(0.05)
    os.killpg(driver.pid, signal.SIGKILL)
    driver.wait()
    assert 2 <= len(finished(tmp_path)) < 8
    sweep = sweep_from_mapping(data)
    records = run_sweep(sweep, tmp_path, backend=sweep.backend("ray"), quiet=True)
    ids = sorted(spec.run_id for spec in sweep.run_specs())
    assert sorted(f"{r['spec']['arm']}__{r['spec']['tag']}__seed0" for r in records) == ids
    assert finished(tmp_path) == ids
    assert not list(tmp_path.glob("*/.*.tmp"))
