"""The cart-pole study's throughput: vectorised Double DQN against the Stable-Baselines3 path.

Both paths run the study's own training function (``stlreward.studies.cartpole``: Table I's
Double DQN, 4 arms, periodic evaluations and logs) in this process with one torch thread:

* vectorised: every arm's ``seeds`` runs in one batch (``train_vectorized``: the 4 arms side by
  side, 40 agents at 10 seeds), as ``stlreward experiment cartpole --workers 1`` runs them;
* SB3: one run per arm (``train_sb3``), the per-run cost that its ``seeds`` × 4 runs repeat.

Printed: aggregate env steps per second of wall-clock and of CPU time (steadier on a shared
machine) for each path, the ratio, and the projected time of the whole study (10 seeds × 4 arms
× 50k steps) on one process. Run with ``--memory`` to also print the peak RSS of one batch of 40
agents (a fresh subprocess, so the figure is that batch's alone).

    python benchmarks/bench_vectorized_dqn.py --steps 20000 --seeds 10
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torch

from stlreward.experiments.arms import run_specs
from stlreward.experiments.records import RunContext, RunSpec
from stlreward.studies import cartpole

STUDY = 10 * 4 * 50_000
"""Env steps of the paper's study: 10 seeds × 4 arms × 50k steps."""


def _contexts(specs: list[RunSpec], root: Path) -> list[RunContext]:
    contexts = []
    for spec in specs:
        (root / spec.run_id).mkdir(parents=True)
        contexts.append(RunContext(spec, root / spec.run_id))
    return contexts


def _time(path: str, seeds: int, steps: int) -> tuple[float, float, int]:
    """Wall seconds, CPU seconds and env steps of every arm, on ``path``."""
    config = cartpole.CartPoleConfig(seeds=seeds, steps=steps)
    specs = run_specs("cartpole", config)
    with tempfile.TemporaryDirectory() as folder:
        start, start_cpu = time.perf_counter(), time.process_time()
        if path == "sb3":  # one run per arm
            firsts = [next(s for s in specs if s.arm == arm) for arm in config.arms]
            for spec, context in zip(firsts, _contexts(firsts, Path(folder)), strict=True):
                cartpole.train_sb3(spec, context)
            done = steps * len(firsts)
        else:  # every arm and seed in one batch
            cartpole.train_vectorized(specs, _contexts(specs, Path(folder)))
            done = steps * len(specs)
        return time.perf_counter() - start, time.process_time() - start_cpu, done


def _peak_rss(agents: int, steps: int) -> float:
    code = (
        "import resource, sys, torch, tempfile; torch.set_num_threads(1)\n"
        "from pathlib import Path\n"
        "from stlreward.studies import cartpole\n"
        "from stlreward.experiments.arms import run_specs\n"
        "sys.path.insert(0, 'benchmarks')\n"
        "from bench_vectorized_dqn import _contexts\n"
        f"config = cartpole.CartPoleConfig(seeds={agents // 4}, steps={steps})\n"
        "specs = run_specs('cartpole', config)\n"
        "cartpole.train_vectorized(specs, _contexts(specs, Path(tempfile.mkdtemp())))\n"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return int(out.stdout.split()[-1]) / 1024  # kB to MiB


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="env steps per run")
    parser.add_argument("--seeds", type=int, default=10, help="seeds per arm")
    parser.add_argument("--memory", action="store_true", help="peak RSS of 40 agents")
    parser.add_argument("--quick", action="store_true", help="2,000 steps, 4 seeds")
    args = parser.parse_args()
    steps, seeds = (2000, 4) if args.quick else (args.steps, args.seeds)
    torch.set_num_threads(1)
    # torch imports its compiler stack (torch._dynamo, seconds) at the first optimizer either
    # path builds; a study pays that once per process, so neither timing below should.
    torch.optim.Adam([torch.zeros(1, requires_grad=True)])
    print(f"cart-pole study, Table I's Double DQN, 4 arms, {steps} steps per run, 1 torch thread")
    rates = {}
    for path, agents in (("sb3", 1), ("vectorized", seeds)):
        wall, cpu, done = _time(path, agents, steps)
        rates[path] = (done / wall, done / cpu)
        batch = "one run at a time" if path == "sb3" else f"{4 * agents} agents in one batch"
        print(
            f"{path:10} {batch:>22}: {done / wall:8.0f} env steps/s wall, "
            f"{done / cpu:8.0f} per CPU s; the 10 x 4 x 50k study: {STUDY / (done / wall) / 60:.1f}"
            " min on one process"
        )
    wall_ratio = rates["vectorized"][0] / rates["sb3"][0]
    cpu_ratio = rates["vectorized"][1] / rates["sb3"][1]
    print(f"ratio vectorized / sb3: {wall_ratio:.1f}x wall, {cpu_ratio:.1f}x CPU")
    if args.memory:
        print(f"peak RSS, one batch of 40 agents: {_peak_rss(40, 2000):.0f} MiB")
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"(this process: peak RSS {peak:.0f} MiB)")


if __name__ == "__main__":
    main()
