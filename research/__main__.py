"""``python -m research COMMAND``: print one analysis of run folders (see ``research``)."""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType

import torch

from research import by_step, comparison, flights, rewards, selection
from research._study import QuadrotorConfig
from stlreward.experiments.config import load_config


def _summary(module: ModuleType) -> str:
    """The first line of a module's docstring as argparse help (which %-formats help)."""
    return (module.__doc__ or "").splitlines()[0].replace("%", "%%")


def main(argv: Sequence[str] | None = None) -> None:
    """Parse ``argv`` and print the analysis it names."""
    parser = argparse.ArgumentParser(prog="python -m research", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    step = commands.add_parser("by-step", help=_summary(by_step))
    step.add_argument("folder", help="FOLDER, or FOLDER:ARM for one arm")
    step.add_argument("--every", type=int, default=500_000, help="show every n-th env step")
    step.add_argument("--against", help="compare with this FOLDER's (or FOLDER:ARM's) runs")
    step.add_argument("--common-seeds", action="store_true", help="only the seeds both ran")
    chosen = commands.add_parser("selection", help=_summary(selection))
    chosen.add_argument("root", type=Path)
    offsets = commands.add_parser("offsets", help="where saved policies come to rest")
    offsets.add_argument("root", type=Path)
    offsets.add_argument("--config", type=Path, help="default: ROOT/config.json")
    noisy = commands.add_parser("noisy", help="the first N vanilla policies, mean and noisy")
    noisy.add_argument("root", type=Path)
    noisy.add_argument("count", type=int)
    yaw = commands.add_parser("yaw", help="hold against heading")
    yaw.add_argument("roots", type=Path, nargs="+")
    yaw.add_argument("--arm", default="vanilla")
    probe = commands.add_parser("yaw-probe", help="a policy's yaw command, and a yaw loop's help")
    probe.add_argument("root", type=Path)
    probe.add_argument("seeds", help="comma-separated, e.g. 70,72")
    commands.add_parser("filtering", help="how often BHNR under filtering is non-zero (JSON)")
    binding = commands.add_parser("slices", help="which conjunct of spec (7) decides BHNR")
    binding.add_argument("root", type=Path)
    compare = commands.add_parser("compare", help=_summary(comparison))
    compare.add_argument("arms", nargs="+", help="LABEL=FOLDER:ARM, the reference first")
    compare.add_argument(
        "--steps", default="1,2,3,4,6,8", help="by-step table: env steps in millions"
    )
    compare.add_argument("--no-fly", action="store_true", help="no peak rate (no re-flights)")
    compare.add_argument("--figure", type=Path, help="write hold against env steps here")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    if args.command == "filtering":
        print(json.dumps(rewards.filtering(), indent=1))
        return
    lines = {
        "by-step": lambda: by_step.table(args.folder, args.every, args.against, args.common_seeds),
        "selection": lambda: selection.lines(args.root),
        "offsets": lambda: flights.offsets_lines(
            args.root,
            load_config(QuadrotorConfig, args.config) if args.config else None,
        ),
        "noisy": lambda: flights.noisy_lines(args.root, args.count),
        "yaw": lambda: flights.yaw_lines(args.roots, args.arm),
        "yaw-probe": lambda: flights.yaw_probe_lines(
            args.root, [int(seed) for seed in args.seeds.split(",")]
        ),
        "slices": lambda: rewards.slices_lines(args.root),
        "compare": lambda: comparison.lines(
            [comparison.Arm.parse(text) for text in args.arms],
            [float(step) * 1e6 for step in args.steps.split(",")],
            fly=not args.no_fly,
            figure_path=args.figure,
        ),
    }[args.command]()
    print("\n".join(lines))


if __name__ == "__main__":
    main()
