"""The ``sweep`` and ``summary`` subcommands of ``stlreward`` (docs/sweeps.md).

Subcommands:
    sweep CONFIG.toml    every cell × arm × seed of a sweep file, locally or on Ray, resumable
    summary SWEEP_DIR    tables, learning curves and sensitivity plots of a sweep's finished runs
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

__all__ = ["add_sweep_commands"]


def _sweep_command(args: argparse.Namespace) -> int:
    from stlreward.experiments.sweep import load_sweep, run_sweep, summarize

    sweep = load_sweep(args.config)
    out = Path(args.out or f"runs/sweep-{Path(args.config).stem}")
    specs = sweep.run_specs()
    if args.dry_run:
        for spec in specs:
            print(spec.run_id)
        print(f"{len(specs)} runs in {len(sweep.cells)} cell(s), into {out}", file=sys.stderr)
        return 0
    backend = sweep.backend(args.backend, address=args.ray_address, workers=args.workers)
    records = run_sweep(sweep, out, backend=backend)
    if records:
        print(f"summary: {summarize(out)}", file=sys.stderr)
    if len(records) < len(specs):
        print(
            f"stlreward: {len(specs) - len(records)} of {len(specs)} runs failed (see their "
            "failed.json); run the same command again to retry them",
            file=sys.stderr,
        )
        return 1
    return 0


def _summary_command(args: argparse.Namespace) -> int:
    from stlreward.experiments.sweep import summarize

    metrics = args.metrics.split(",") if args.metrics else None
    summary = summarize(args.sweep_dir, metrics=metrics)
    print(summary.read_text())
    print(f"summary: {summary}", file=sys.stderr)
    return 0


def add_sweep_commands(commands: argparse._SubParsersAction[Any]) -> None:
    """Add the ``sweep`` and ``summary`` subcommands to ``stlreward``'s subparsers."""
    sweep = commands.add_parser(
        "sweep",
        help="run a case study over a grid of settings (arms × seeds in every cell)",
        description="Run every cell × arm × seed of a sweep file (TOML: experiment, [base], "
        "[grid]; see docs/sweeps.md) on local processes or on Ray, then write the summary. "
        "Resumable: finished runs are kept; run the same command again to do the rest.",
    )
    sweep.add_argument("config", help="the sweep file (TOML)")
    sweep.add_argument("--out", help="output folder (default runs/sweep-<config name>)")
    sweep.add_argument(
        "--backend",
        choices=["local", "ray"],
        default="local",
        help="local processes (default) or Ray tasks (pip install 'stlreward[ray]')",
    )
    sweep.add_argument(
        "--ray-address",
        metavar="ADDRESS",
        help="with --backend ray: the cluster, e.g. auto (this machine is a node of it) or "
        "ray://HEAD:10001 (Ray Client); default: a local Ray instance",
    )
    sweep.add_argument(
        "--workers", type=int, help="local backend: runs at once (default: the base workers)"
    )
    sweep.add_argument(
        "--dry-run", action="store_true", help="list the run ids and stop, running nothing"
    )
    sweep.set_defaults(handler=_sweep_command)

    summary = commands.add_parser(
        "summary",
        help="tables, learning curves and sensitivity plots of a sweep's finished runs",
        description="Aggregate the finished runs of a sweep folder: for each cell, the case "
        "study's table (mean [95% CI] over seeds) and learning curves; for each swept "
        "setting, each metric against its values, one line per arm. Writes summary.md and "
        "the figures into the folder and prints summary.md.",
    )
    summary.add_argument("sweep_dir", help="the sweep's output folder")
    summary.add_argument(
        "--metrics", help="comma-separated metrics to plot against each swept setting"
    )
    summary.set_defaults(handler=_summary_command)
