"""The online monitor against rtamt 0.4.10's online monitor, measured in one process.

Run: python benchmarks/bench_monitor.py [--quick]

Prints, per update of one trace (both tools fed the same samples, values checked equal where
both give one):
  1. rtamt's ``update`` time / ``sr.Monitor.update`` time for the specs of the issue that asked
     for the monitor (goal >= 50 at small windows);
  2. the window ratio: ``sr.Monitor`` with [0:1000] / with [0:10], for always, historically and
     since (goal <= 1.5);
  3. one update of a batch of 256 envs / 256 single updates (goal <= 1/100), against the
     compiled single update (what one env runs) and against the general one (the per-node path
     the batch runs, which one env ran before the compiled update).
Each time is the best of several rounds, rounds interleaving the tools so both see the same
machine load.
"""

from __future__ import annotations

import argparse
import logging
import math
import time
from collections.abc import Callable

import numpy as np
import rtamt

import stlreward as sr

SPECS = [
    "historically[0:10]((x < 0.5) and once[0:5](y > 0.1))",
    "always[0:10](x < 0.5)",
    "historically[0:1000](x < 0.5)",
    "(x < 0.5) since[0:100] (y > 0.1)",
]
WINDOWS = [
    ("always[0:{w}](x < 0.5)", "always"),
    ("historically[0:{w}](x < 0.5)", "historically"),
    ("(x < 0.5) since[0:{w}] (y > 0.1)", "since"),
]


def samples(length: int, seed: int = 0) -> list[dict[str, float]]:
    rng = np.random.default_rng(seed)
    x, y = rng.random(length) * 0.6, rng.random(length)
    return [{"x": float(a), "y": float(b)} for a, b in zip(x, y, strict=True)]


def rtamt_run(spec_text: str, trace: list[dict[str, float]]) -> Callable[[], list[float]]:
    def run() -> list[float]:
        spec = rtamt.StlDiscreteTimeOnlineSpecification()
        spec.declare_var("x", "float")
        spec.declare_var("y", "float")
        spec.spec = spec_text
        spec.parse()
        spec.pastify()
        return [spec.update(k, list(s.items())) for k, s in enumerate(trace)]

    return run


def ours_run(
    spec_text: str, trace: list[dict[str, float]], compiled: bool = True
) -> Callable[[], list[float]]:
    monitor = sr.Monitor(spec_text)
    monitor._COMPILE = compiled  # False: the general path, for the batch's second ratio

    def run() -> list[float]:
        monitor.reset()
        update = monitor.update
        return [update(s) for s in trace]

    return run


def best_per_update(runs: list[Callable[[], object]], updates: int, rounds: int) -> list[float]:
    """Best seconds per update of each run over ``rounds`` interleaved rounds."""
    best = [math.inf] * len(runs)
    for _ in range(rounds):
        for i, run in enumerate(runs):
            start = time.perf_counter()
            run()
            best[i] = min(best[i], (time.perf_counter() - start) / updates)
    return best


def check_equal(ours: list[float], theirs: list[float], spec: str) -> None:
    for k, (a, b) in enumerate(zip(ours, theirs, strict=True)):
        if not math.isnan(a) and a != b:
            raise AssertionError(f"{spec}: update {k} ours {a}, rtamt {b}")


def against_rtamt(length: int, rounds: int) -> None:
    print(f"1. one update of one trace ({length} updates), rtamt 0.4.10 online / sr.Monitor")
    for spec in SPECS:
        trace = samples(length)
        theirs, ours = rtamt_run(spec, trace), ours_run(spec, trace)
        check_equal(ours(), theirs(), spec)
        t_rtamt, t_ours = best_per_update([theirs, ours], length, rounds)
        print(
            f"   {spec:56s} rtamt {t_rtamt * 1e6:8.1f} us  ours {t_ours * 1e6:6.2f} us  "
            f"ratio {t_rtamt / t_ours:7.1f}x"
        )


def window_ratio(length: int, rounds: int) -> None:
    print(f"2. window width: sr.Monitor per update with [0:1000] / with [0:10] ({length} updates)")
    trace = samples(length)
    for template, name in WINDOWS:
        narrow = ours_run(template.format(w=10), trace)
        wide = ours_run(template.format(w=1000), trace)
        t_narrow, t_wide = best_per_update([narrow, wide], length, rounds)
        print(
            f"   {name:13s} [0:10] {t_narrow * 1e6:6.2f} us  [0:1000] {t_wide * 1e6:6.2f} us  "
            f"ratio {t_wide / t_narrow:5.2f}"
        )


def batch_ratio(length: int, rounds: int, envs: int = 256) -> None:
    print(f"3. a batch of {envs} envs per update / {envs} single updates")
    rng = np.random.default_rng(1)
    x, y = rng.random((length, envs)) * 0.6, rng.random((length, envs))
    for spec in SPECS[:2] + ["(x < 0.5) since[0:10] (y > 0.1)"]:
        batch = sr.Monitor(spec, num_envs=envs)
        batch_samples = [{"x": x[k], "y": y[k]} for k in range(length)]

        def run_batch(monitor: sr.Monitor = batch, trace: list = batch_samples) -> None:
            monitor.reset()
            for sample in trace:
                monitor.update(sample)

        single = ours_run(spec, samples(length))
        general = ours_run(spec, samples(length), compiled=False)
        t_batch, t_single, t_general = best_per_update([run_batch, single, general], length, rounds)
        print(
            f"   {spec:56s} batch {t_batch * 1e6:6.1f} us  single {t_single * 1e6:5.2f} us "
            f"ratio 1/{envs * t_single / t_batch:3.0f}  general {t_general * 1e6:5.2f} us "
            f"ratio 1/{envs * t_general / t_batch:3.0f}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer updates (CI)")
    args = parser.parse_args()
    logging.getLogger().setLevel(logging.ERROR)  # rtamt logs a warning per undeclared variable
    # best of 7: the tools share the machine with whatever else runs; the ratios are what count
    length, rounds = (300, 2) if args.quick else (1200, 7)
    against_rtamt(length, rounds)
    window_ratio(4 * length, rounds)
    batch_ratio(length, rounds)


if __name__ == "__main__":
    main()
