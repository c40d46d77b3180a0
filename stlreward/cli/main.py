"""The ``stlreward`` command line.

Subcommands:
    robustness SPEC TRACE.csv   robustness of SPEC at every step of a CSV trace (CSV out)
    experiment CASE             a case study of the paper: every arm × seed, then its report
    sweep CONFIG                a grid of settings × arms × seeds, locally or on Ray
    summary SWEEP_DIR           tables and figures of a sweep's finished runs
    demo                        the paper's Example 1 and the cart-pole spec on real traces
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from stlreward.cli.sweep import add_sweep_commands
from stlreward.errors import SignalShapeError, STLError, STLSyntaxError, UsageError
from stlreward.experiments import registry
from stlreward.semantics import Algebra, Smooth, compile_formula, explain, robustness
from stlreward.semantics.named import SEMANTICS, resolve_semantics

__all__ = ["main"]


def _semantics(name: str, temperature: float | None) -> str | Algebra:
    if temperature is not None:
        if name != "smooth":
            raise STLError(f"--temperature applies to --semantics smooth, not {name!r}")
        return Smooth(temperature)
    return resolve_semantics(name)


def _robustness_command(args: argparse.Namespace) -> int:
    from stlreward.cli.traces import read_trace

    trace = read_trace(args.trace, args.time_column)
    time_dt = trace.sampling_period()
    dt = args.dt if args.dt is not None else (time_dt or 1.0)
    if args.dt is not None and time_dt is not None and not np.isclose(args.dt, time_dt):
        print(
            f"warning: --dt {args.dt:g} differs from the time column's period {time_dt:g}; "
            "using --dt",
            file=sys.stderr,
        )
    semantics = _semantics(args.semantics, args.temperature)
    if args.plot:
        _check_plot_format(args.plot)  # before any work, not after it
    plan = compile_formula(args.spec, semantics, dt)
    for name in plan.signals:
        value = trace.signals.get(name)
        if value is not None and np.ndim(value) > 1 and name not in plan.vectors:
            raise SignalShapeError(
                f"signal {name!r} is a vector in {args.trace} (columns {name}[0], {name}[1], "
                f"...), but the spec uses it as a scalar: write norm({name}) or {name}[i]"
            )
    if args.explain:  # every sub-formula's trace, the spec's own first
        why = explain(args.spec, trace.signals, semantics=semantics, dt=dt)
        columns = list(why.traces().items())
    else:
        columns = [("robustness", robustness(args.spec, trace.signals, semantics, dt))]
    out = open(args.output, "w", newline="") if args.output else sys.stdout
    try:
        writer = csv.writer(out)
        writer.writerow(["step", "time", *(name for name, _ in columns)])
        for step in range(len(columns[0][1])):
            time = trace.time[step] if trace.time is not None else step * dt
            writer.writerow([step, f"{time:.10g}", *(repr(float(v[step])) for _, v in columns)])
    finally:
        if out is not sys.stdout:
            out.close()
    if args.plot:
        from stlreward.cli.plotting import plot_robustness

        label = semantics if isinstance(semantics, str) else semantics.name
        curves = [(f"ρ ({label})", values) for _, values in columns]
        titles = [text for text, _ in columns] if args.explain else None
        plot_robustness(
            args.plot, trace.signals, curves, dt, args.spec, time=trace.time, panel_titles=titles
        )
        print(f"wrote {args.plot}", file=sys.stderr)
    return 0


def _check_plot_format(path: str) -> None:
    from stlreward.cli.plotting import supported_formats

    suffix = Path(path).suffix.lstrip(".").lower()
    formats = supported_formats()
    if suffix not in formats:
        raise UsageError(
            f"--plot {path}: the figure's format comes from its extension, and "
            f"{suffix or 'none'!r} is not one matplotlib writes ({', '.join(sorted(formats))})"
        )


def _experiment_command(args: argparse.Namespace) -> int:
    import dataclasses
    import shlex

    from stlreward.experiments.config import load_config

    case = registry.get(args.case)
    config = load_config(case.config_class, args.config)
    overrides: dict[str, Any] = {
        key: value
        for key, value in (
            ("seeds", args.seeds),
            ("first_seed", args.first_seed),
            ("steps", args.steps),
            ("workers", args.workers),
            ("arms", tuple(args.arms.split(",")) if args.arms else None),
        )
        if value is not None
    }
    flags = {"first_seed": "--first-seed", "workers": "--workers", "arms": "--arms"}
    for key, flag in flags.items():  # a case study of one's own may lack these settings
        if key in overrides and not hasattr(config, key):
            raise STLError(f"{flag}: case study {args.case!r} has no setting {key!r}")
    if args.eval_every is not None:
        if not hasattr(config, "evaluation"):
            raise STLError(f"--eval-every: case study {args.case!r} has no evaluation settings")
        overrides["evaluation"] = dataclasses.replace(config.evaluation, every=args.eval_every)
    config = dataclasses.replace(config, **overrides)
    out = args.out or f"runs/{args.case}"
    command = "stlreward " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    report = case.run_experiment(config, out, command=command)
    print(report.read_text())
    print(f"report: {report}", file=sys.stderr)
    return 0


def _demo_command(args: argparse.Namespace) -> int:
    from stlreward.cli.demo import run_demo

    run_demo(args.out)
    return 0


class _Parser(argparse.ArgumentParser):
    """Usage errors as one line on standard error, exit status 2 (as every error of the CLI)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _one_line(error: BaseException) -> str:
    """An error's message on one line (a syntax error's caret becomes its column and text)."""
    if isinstance(error, STLSyntaxError):
        return f"{error.reason} (column {error.column}) in {error.text!r}"
    return " ".join(line.strip() for line in str(error).splitlines() if line.strip())


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``stlreward``."""
    parser = _Parser(
        prog="stlreward", description="STL specifications as rewards for reinforcement learning."
    )
    commands = parser.add_subparsers(dest="command", required=True)

    rob = commands.add_parser(
        "robustness",
        help="robustness of a spec at every step of a CSV trace",
        description="Print the robustness of SPEC at every step of TRACE.csv as CSV "
        "(step,time,robustness; with --explain, step,time and every sub-formula's robustness). "
        "The CSV has a header of signal names; columns pos[0], pos[1] "
        "form a vector signal pos. The time column (the column named 'time', or 't' where "
        "there is no 'time'; see --time-column) is no signal: it gives the sampling period and "
        "the output's and the plot's times.",
    )
    rob.add_argument(
        "spec", help="the STL spec, e.g. 'always((x < 0.5) and eventually[0:10](y > 0.1))'"
    )
    rob.add_argument("trace", help="CSV file of signals")
    rob.add_argument("--semantics", default="classical", choices=SEMANTICS)
    rob.add_argument(
        "--temperature", type=float, help="temperature of the smooth semantics (default 1)"
    )
    rob.add_argument(
        "--dt", type=float, help="sampling period (default: from the time column, else 1)"
    )
    rob.add_argument(
        "--time-column",
        metavar="NAME",
        help="the time column (default: 'time', else 't'); '' reads every column as a signal",
    )
    rob.add_argument("--output", "-o", help="write the CSV here instead of standard output")
    rob.add_argument("--plot", metavar="PNG", help="also draw the signals and the robustness")
    rob.add_argument(
        "--explain",
        action="store_true",
        help="one column (and with --plot one panel) per sub-formula, headed by its text, "
        "the spec's own first",
    )
    rob.set_defaults(handler=_robustness_command)

    experiment = commands.add_parser(
        "experiment",
        help="train every arm over many seeds and compare them (a case study of the paper)",
        description="Run a case study: every reward arm × seed, in parallel processes, "
        "resumable (finished runs are kept; run the same command again to continue), then "
        "write the figure and a report with 95% confidence intervals into the output folder.",
    )
    experiment.add_argument(
        "case",
        choices=registry.names(),
        help="the case study (the package's, or one registered before main(); see "
        "docs/adding_a_case_study.md)",
    )
    experiment.add_argument(
        "--config", help="TOML file overriding the defaults (the paper's values)"
    )
    experiment.add_argument("--seeds", type=int, help="seeds per arm")
    experiment.add_argument(
        "--first-seed", type=int, help="the first seed (default 0): seeds first … first+seeds-1"
    )
    experiment.add_argument("--steps", type=int, help="environment steps per run")
    experiment.add_argument("--workers", type=int, help="parallel runs")
    experiment.add_argument("--arms", help="comma-separated arms, e.g. vanilla,bhnr")
    experiment.add_argument("--eval-every", type=int, help="env steps between evaluations")
    experiment.add_argument("--out", help="output folder (default runs/CASE)")
    experiment.set_defaults(handler=_experiment_command)

    demo = commands.add_parser(
        "demo", help="the paper's Example 1 and the cart-pole spec on real traces"
    )
    demo.add_argument("--out", default="demo_output", help="folder for the figures")
    demo.set_defaults(handler=_demo_command)
    add_sweep_commands(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``stlreward`` console script; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        status: int = args.handler(args)
    except (STLError, OSError) as error:
        print(f"stlreward: error: {_one_line(error)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("stlreward: interrupted", file=sys.stderr)
        return 130
    except Exception as error:  # a defect of ours, still one line; the traceback on request
        if os.environ.get("STLREWARD_TRACEBACK"):
            raise
        print(
            f"stlreward: error: {type(error).__name__}: {_one_line(error)} (an unexpected "
            "error: set STLREWARD_TRACEBACK=1 for the traceback, and please report it)",
            file=sys.stderr,
        )
        return 2
    return status


if __name__ == "__main__":
    sys.exit(main())
