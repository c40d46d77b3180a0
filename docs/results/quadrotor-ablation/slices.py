"""Which conjunct of spec (7) decides BHNR's reward on a policy's episodes (quadrotor.md).

Reads evaluation episodes saved by ``explore.py --save`` (``states<k>`` per seed) and prints,
per seed, over the episodes' steps:

* the per-step binding share of each top-level conjunct of ``G(reach & rate)`` under classical
  semantics (what ``stl.csv`` logs during training: which conjunct is the lesser at a step);
* over every τ_p-step partial signal (BHNR's slices, τ_p = 100), the share of slices whose
  minimum, ρ(G(reach & rate), slice, 0), is attained by each conjunct — the conjunct that sets
  the reward BHNR gives that slice (read off the conjuncts' traces on the whole episode, an
  approximation of BHNR's bounded-horizon value on the slice alone);
* the mean of each conjunct's minimum over the slices (m for reach, rad/s for rate)::

    python docs/results/quadrotor-ablation/slices.py runs/v14.npz
"""

from __future__ import annotations

import argparse

import numpy as np

import stlreward as sr
from stlreward.envs.quadrotor_v0 import DT
from stlreward.shaping.statistics import top_level_conjunction
from stlreward.studies.quadrotor import SPEC

PARTIAL_LENGTH = 100


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("episodes", help=".npz written by explore.py --save")
    args = parser.parse_args()
    spec = sr.parse(SPEC)
    conjunction = top_level_conjunction(spec)
    assert conjunction is not None
    with np.load(args.episodes) as data:
        seeds = {key: data[key] for key in sorted(data.files)}
    for name, states in seeds.items():
        step_share = np.zeros(2)
        slice_share, slice_min, steps, slices = np.zeros(2), np.zeros(2), 0, 0
        for episode in states:
            episode = episode[1:][~np.isnan(episode[1:, 0])]  # the states the actions reached
            signals = {
                "pos": episode[:, 0:3],
                "goal": episode[:, 12:15],
                "omega": episode[:, 9:12],
            }
            why = sr.explain(spec, signals, "classical", DT)
            texts = why.operands(conjunction)
            step_share += [why.binding_share(conjunction)[t] * len(episode) for t in texts]
            steps += len(episode)
            traces = np.stack([why[t] for t in texts])  # (2, T): each conjunct's trace
            for start in range(0, len(episode) - PARTIAL_LENGTH + 1, PARTIAL_LENGTH):
                window = traces[:, start : start + PARTIAL_LENGTH].min(axis=1)
                slice_share[int(np.argmin(window))] += 1
                slice_min += window
                slices += 1
        print(
            f"{name}: per-step binding reach {step_share[0] / steps:.2f} / rate "
            f"{step_share[1] / steps:.2f}; slices decided by reach {slice_share[0] / slices:.2f}"
            f" / rate {slice_share[1] / slices:.2f}; mean slice minimum reach "
            f"{slice_min[0] / slices:+.3f} m, rate {slice_min[1] / slices:+.3f} rad/s "
            f"({slices} slices of {PARTIAL_LENGTH} steps)"
        )


if __name__ == "__main__":
    main()
