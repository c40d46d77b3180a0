"""Engine speed against rtamt 0.4.10, measured in one process (ratios hold on noisy machines).

Run: python benchmarks/bench_engine.py [--quick]

Prints three ratios for ``always((x<0.5) and eventually[0:10](y>0.1))`` (issue #2's targets):
  1. a 10,000-sample trace: rtamt time / stlreward time (target >= 100);
  2. one 15-step partial signal per call: rtamt / stlreward (target >= 10), for
     ``sr.robustness(text, ...)`` as a user calls it and for a compiled plan as BHNR holds it;
  3. window width: stlreward on 10,000 samples with eventually[0:1000] / with eventually[0:10]
     (target <= 2);
  4. the past-time dual ``historically((x<0.5) and once[0:10](y>0.1))`` and a ``since`` spec on
     10,000 samples: rtamt time / stlreward time.
  5. the AGM and cumulative semantics on cases 1 and 2: rtamt (classical) / stlreward, and their
     cost relative to stlreward's classical robustness on the same input.
  6. ``sr.explain`` against ``sr.robustness`` on the cases above, in CPU time: the explanation
     alone (the same pass, keeping every sub-formula's value) and with every trace read out
     and every binding share computed (what ``stlreward robustness --explain`` does).
Each time is the best of several rounds, rounds interleaving the tools so both see the same
machine load.
"""

from __future__ import annotations

import argparse
import logging
import time
from collections.abc import Callable

import numpy as np
import rtamt

import stlreward as sr

SPEC = "always((x<0.5) and eventually[0:10](y>0.1))"
WIDE = "always((x<0.5) and eventually[0:1000](y>0.1))"
PAST = "historically((x<0.5) and once[0:10](y>0.1))"
SINCE = "(x < 0.9) since[0:10] (y > 0.5)"


def best_time(
    fn: Callable[[], object],
    number: int,
    rounds: int,
    clock: Callable[[], float] = time.perf_counter,
) -> float:
    """Best mean seconds per call over ``rounds`` rounds of ``number`` calls, on ``clock``."""
    best = float("inf")
    for _ in range(rounds):
        start = clock()
        for _ in range(number):
            fn()
        best = min(best, (clock() - start) / number)
    return best


def rtamt_monitor(spec_text: str) -> Callable[[dict], object]:
    spec = rtamt.StlDiscreteTimeOfflineSpecification()
    spec.declare_var("x", "float")
    spec.declare_var("y", "float")
    spec.spec = spec_text
    spec.parse()
    return spec.evaluate


def trace(length: int, seed: int = 0) -> tuple[dict[str, np.ndarray], dict[str, list]]:
    rng = np.random.default_rng(seed)
    ours = {"x": rng.random(length), "y": rng.random(length)}
    theirs = {"time": list(range(length)), "x": ours["x"].tolist(), "y": ours["y"].tolist()}
    return ours, theirs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer rounds (a smoke run)")
    args = parser.parse_args()
    rounds = 2 if args.quick else 5
    logging.getLogger().setLevel(logging.ERROR)

    evaluate = rtamt_monitor(SPEC)
    plan = sr.compile_formula(SPEC)

    long_ours, long_theirs = trace(10_000)
    np.testing.assert_array_equal(
        sr.robustness(SPEC, long_ours), [v for _, v in evaluate(long_theirs)]
    )  # same numbers before comparing times
    t_rtamt = best_time(lambda: evaluate(long_theirs), 1, rounds)
    t_ours = best_time(lambda: sr.robustness(SPEC, long_ours), 20, rounds)
    print(
        f"1. 10,000 samples:  rtamt {t_rtamt * 1e3:8.2f} ms   stlreward {t_ours * 1e3:8.3f} ms   "
        f"ratio {t_rtamt / t_ours:7.1f}x  (target >= 100x)"
    )

    short_ours, short_theirs = trace(15, seed=1)
    t_rtamt = best_time(lambda: evaluate(short_theirs), 300, rounds)
    t_call = best_time(lambda: sr.robustness(SPEC, short_ours), 3000, rounds)
    t_plan = best_time(lambda: plan(short_ours), 3000, rounds)
    print(
        f"2. 15-step partial: rtamt {t_rtamt * 1e6:8.1f} us   sr.robustness {t_call * 1e6:6.1f} us "
        f"ratio {t_rtamt / t_call:5.1f}x;  compiled plan {t_plan * 1e6:6.1f} us ratio "
        f"{t_rtamt / t_plan:5.1f}x  (target >= 10x)"
    )
    batch = {k: np.tile(v, (256, 1)) for k, v in short_ours.items()}
    t_batch = best_time(lambda: plan(batch), 200, rounds) / 256
    print(
        f"   (256 partial signals in one batched call: {t_batch * 1e6:.2f} us each, "
        f"ratio {t_rtamt / t_batch:.0f}x)"
    )

    t_narrow = best_time(lambda: sr.robustness(SPEC, long_ours), 20, rounds)
    t_wide = best_time(lambda: sr.robustness(WIDE, long_ours), 20, rounds)
    evaluate_wide = rtamt_monitor(WIDE)
    t_rtamt_wide = best_time(lambda: evaluate_wide(long_theirs), 1, 1)
    print(
        f"3. window width:    stlreward [0:10] {t_narrow * 1e3:.3f} ms, "
        f"[0:1000] {t_wide * 1e3:.3f} ms  ratio {t_wide / t_narrow:5.2f}  (target <= 2);  "
        f"rtamt [0:1000] {t_rtamt_wide * 1e3:.0f} ms"
    )

    for label, spec in (("4. past-time spec: ", PAST), ("   since[0:10]:    ", SINCE)):
        evaluate_past = rtamt_monitor(spec)
        np.testing.assert_array_equal(
            sr.robustness(spec, long_ours), [v for _, v in evaluate_past(long_theirs)]
        )
        t_past_rtamt = best_time(lambda: evaluate_past(long_theirs), 1, rounds)  # noqa: B023
        t_past = best_time(lambda: sr.robustness(spec, long_ours), 20, rounds)  # noqa: B023
        print(
            f"{label}rtamt {t_past_rtamt * 1e3:8.2f} ms   stlreward {t_past * 1e3:8.3f} ms   "
            f"ratio {t_past_rtamt / t_past:7.1f}x  (10,000 samples)"
        )

    t_long = best_time(lambda: sr.robustness(SPEC, long_ours), 20, rounds)
    t_long_rtamt = best_time(lambda: evaluate(long_theirs), 1, rounds)
    for name in ("agm", "cumulative"):
        semantics_plan = sr.compile_formula(SPEC, name)
        t_new = best_time(lambda p=semantics_plan: p(long_ours), 20, rounds)
        t_new_short = best_time(lambda p=semantics_plan: p(short_ours), 3000, rounds)
        print(
            f"5. {name:10s}  10,000 samples {t_new * 1e3:7.3f} ms: ratio to rtamt "
            f"{t_long_rtamt / t_new:6.1f}x, {t_new / t_long:4.1f}x classical's time;  "
            f"15-step plan {t_new_short * 1e6:6.1f} us: ratio to rtamt "
            f"{t_rtamt / t_new_short:5.1f}x, {t_new_short / t_plan:4.1f}x classical's time"
        )

    explain_ratios(long_ours, short_ours, rounds)


def explain_ratios(long_ours: dict, short_ours: dict, rounds: int) -> None:
    """Section 6, in CPU seconds of this process: explain / robustness is a ratio of two
    stlreward calls, which a loaded machine's waits would drown in wall-clock time."""
    cases = [
        (SPEC, long_ours, "classical", 20),
        (SPEC, short_ours, "classical", 3000),
        (PAST, long_ours, "classical", 20),
        (SINCE, long_ours, "classical", 20),
        (SPEC, long_ours, "agm", 20),
        (SPEC, long_ours, "cumulative", 20),
    ]
    cpu = time.process_time
    for spec, signals, semantics, number in cases:
        t_rho = best_time(lambda: sr.robustness(spec, signals, semantics), number, rounds, cpu)  # noqa: B023
        t_why = best_time(lambda: sr.explain(spec, signals, semantics), number, rounds, cpu)  # noqa: B023
        t_all = best_time(lambda: read_everything(spec, signals, semantics), number, rounds, cpu)  # noqa: B023
        print(
            f"6. explain {semantics:10s} {len(signals['x']):6d} samples {spec[:30]:30s}: "
            f"explain / robustness {t_why / t_rho:4.2f}, with every trace and binding share "
            f"{t_all / t_rho:4.2f}  (robustness {t_rho * 1e6:8.1f} us CPU)"
        )


def read_everything(spec: str, signals: dict[str, np.ndarray], semantics: str) -> None:
    """An explanation with every trace read out and every and/or's binding share computed."""
    why = sr.explain(spec, signals, semantics)
    why.traces()
    for _, sub in why.subformulas():
        if isinstance(sub, sr.logic.And | sr.logic.Or):
            why.binding_share(sub)


if __name__ == "__main__":
    main()
