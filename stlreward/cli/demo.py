"""``stlreward demo``: the paper's Example 1 and the cart-pole spec (5) on real traces.

Example 1 samples x(t) = sin(2πt) every 0.125 and evaluates G(x >= -1) and F(G[0,1](x >= 0)).
The cart-pole part runs Gymnasium's CartPole-v1 under two hand-written controllers, one that
balances the pole but lets the cart drift (the reward hacking the paper describes) and one that
also centres the cart, and scores both with spec (5): their vanilla returns are equal, their STL
values are not.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from stlreward.errors import DependencyNotInstalled
from stlreward.semantics import robustness
from stlreward.shaping import BHNR

__all__ = ["run_demo", "CARTPOLE_SPEC"]

CARTPOLE_SPEC = "G(F(abs(x_dot) < 0.01) & abs(theta) < 2 deg & abs(x) < 0.5)"
CARTPOLE_DT = 0.02  # CartPole-v1 integrates with tau = 0.02 s
PARTIAL_LENGTH = 15  # the paper's Table I
# Linear gains on (x, x_dot, theta, theta_dot): push right when the weighted sum is positive.
CONTROLLERS = {
    "drifting (pole only)": (0.0, 0.0, 1.0, 0.3),
    "centring (full state)": (0.02, 0.1, 1.0, 0.2),
}


def example_1(out: Path) -> None:
    """Evaluate the paper's Example 1 and plot it."""
    from stlreward.cli.plotting import plot_robustness

    dt = 0.125
    x = {"x": np.sin(2 * np.pi * np.arange(16) * dt)}
    print("Example 1: x(t) = sin(2πt) sampled every 0.125 s, two periods (16 samples)")
    for spec in ("G(x >= -1)", "F(G[0,1](x >= 0))"):
        classical = robustness(spec, x, "classical", dt)[0]
        filtering = robustness(spec, x, "filtering", dt)[0]
        verdict = "holds" if classical >= 0 else "is violated"
        print(
            f"  {spec:20} classical ρ = {classical:+.4f}   filtering = {filtering:.4f}   {verdict}"
        )
    print(
        "  The paper says F(G[0,1](x >= 0)) holds; it does not: a window of length 1 holds 9\n"
        "  samples, a whole period, so every window contains a negative sample."
    )
    curves = [
        (spec, robustness(spec, x, "classical", dt)) for spec in ("x >= -1", "G[0,1](x >= 0)")
    ]
    path = plot_robustness(out / "example1.png", x, curves, dt, "Example 1: x(t) = sin(2πt)")
    print(f"  figure: {path}")


def cartpole_trace(
    gains: tuple[float, float, float, float], seed: int = 0
) -> dict[str, NDArray[np.float64]]:
    """One CartPole-v1 episode under a linear bang-bang controller, as named signals."""
    try:
        import gymnasium as gym
    except ImportError as error:
        raise DependencyNotInstalled(
            "the cart-pole demo needs Gymnasium: pip install 'stlreward[rl]'"
        ) from error
    env = gym.make("CartPole-v1")
    obs, _ = env.reset(seed=seed)
    states = []
    done = False
    while not done:
        action = int(np.dot(gains, obs) > 0)
        obs, _, terminated, truncated, _ = env.step(action)
        states.append(obs)  # a step's sample is the state its action reached
        done = terminated or truncated
    env.close()
    s = np.asarray(states, dtype=np.float64)
    return {"x": s[:, 0], "x_dot": s[:, 1], "theta": s[:, 2], "theta_dot": s[:, 3]}


def bhnr_rewards(shaper: BHNR, trace: dict[str, NDArray[np.float64]]) -> NDArray[np.float64]:
    """Rewards of consecutive partial signals of PARTIAL_LENGTH steps (the paper's eq. 3)."""
    length = len(trace["x"])
    parts = [
        shaper.rewards({k: v[i : i + PARTIAL_LENGTH] for k, v in trace.items()})
        for i in range(0, length, PARTIAL_LENGTH)
    ]
    return np.concatenate(parts)


def cartpole(out: Path) -> None:
    """Score two cart-pole controllers with spec (5) and plot the drifting one."""
    from stlreward.cli.plotting import plot_robustness

    filtering = BHNR(CARTPOLE_SPEC, "filtering", dt=CARTPOLE_DT)
    classical = BHNR(CARTPOLE_SPEC, "classical", dt=CARTPOLE_DT)
    print(f"\nCart-pole, spec (5): {CARTPOLE_SPEC}")
    print(f"  BHNR rewards from partial signals of {PARTIAL_LENGTH} steps (dt = {CARTPOLE_DT} s)")
    header = (
        f"  {'controller':24}{'steps':>6}{'max|x|':>8}{'ρ(spec)':>10}"
        f"{'BHNR filt.':>12}{'BHNR class.':>13}"
    )
    print(header)
    for name, gains in CONTROLLERS.items():
        trace = cartpole_trace(gains)
        rho = robustness(CARTPOLE_SPEC, trace, "classical", CARTPOLE_DT)[0]
        r_filtering, r_classical = bhnr_rewards(filtering, trace), bhnr_rewards(classical, trace)
        print(
            f"  {name:24}{len(trace['x']):>6}{np.abs(trace['x']).max():>8.3f}{rho:>+10.4f}"
            f"{r_filtering.mean():>12.4f}{r_classical.mean():>+13.4f}"
        )
        if name.startswith("drifting"):
            path = plot_robustness(
                out / "cartpole.png",
                {k: trace[k] for k in ("x", "x_dot", "theta")},
                [("BHNR (filtering)", r_filtering), ("BHNR (classical)", r_classical)],
                CARTPOLE_DT,
                f"CartPole-v1, {name} controller: {CARTPOLE_SPEC}",
            )
    print(
        "  Both controllers earn the full vanilla return (500); spec (5) tells them apart:\n"
        "  the drifting cart leaves |x| < 0.5, and neither bang-bang controller ever holds\n"
        "  |x_dot| < 0.01, which is why both ρ(spec) are negative."
    )
    print(f"  figure: {path}")


def run_demo(out_dir: str | Path = "demo_output") -> None:
    """Run both parts, writing figures to ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    example_1(out)
    cartpole(out)
