"""AGM and cumulative robustness: worked values, the loop reference, and the papers' properties."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import stlreward as sr
from stlreward.errors import SemanticsError
from stlreward.logic import Always, And, Eventually, Formula, Not, Or, Until
from tests.semantics import reference_means
from tests.strategies import classic_formulas as formulas
from tests.strategies import intervals, predicates, traces

SETTINGS = settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
POSITIVE = sr.Cumulative(part="positive")
NEGATIVE = sr.Cumulative(part="negative")

# Formulas without F or U (where cumulative is classical robustness split in two), and formulas
# in negation normal form (negation on predicates only, so no F or U under a negation).
no_sums = st.recursive(
    predicates,
    lambda sub: st.one_of(
        sub.map(Not),
        st.builds(And, sub, sub),
        st.builds(Or, sub, sub),
        st.builds(Always, sub, intervals()),
    ),
    max_leaves=6,
)
negation_normal = st.recursive(
    st.one_of(predicates, predicates.map(Not)),
    lambda sub: st.one_of(
        st.builds(And, sub, sub),
        st.builds(Or, sub, sub),
        st.builds(Always, sub, intervals()),
        st.builds(Eventually, sub, intervals()),
        st.builds(Until, sub, sub, intervals()),
    ),
    max_leaves=6,
)


# -- worked values (computed by hand below; the papers' numeric examples were not available) ----
def test_agm_worked_values() -> None:
    x = {"x": np.array([0.5, 0.2, -0.4])}
    # one violation in the window: the mean of the non-positive parts, (0 + 0 - 0.4) / 3
    np.testing.assert_allclose(sr.robustness("G(x > 0)", x, "agm"), [-0.4 / 3, -0.2, -0.4])
    # all satisfied: (1.5 * 1.2)^(1/2) - 1
    assert sr.robustness("G[0,1](x > 0)", x, "agm")[0] == pytest.approx(math.sqrt(1.8) - 1)
    # F at t = 0: mean of the positive parts, (0.5 + 0.2 + 0) / 3; at t = 2 none: 1 - (1.4)^1
    np.testing.assert_allclose(sr.robustness("F(x > 0)", x, "agm"), [0.7 / 3, 0.1, -0.4])
    # margins are clipped to [-1, 1] after dividing by the scale
    wide = {"x": np.array([3.0, -0.5])}
    np.testing.assert_allclose(sr.robustness("x > 0", wide, "agm"), [1.0, -0.5])
    np.testing.assert_allclose(sr.robustness("x > 0", wide, sr.AGM(scale=4.0)), [0.75, -0.125])


def test_agm_until_worked_value() -> None:
    # φ = x > 0 gives [1, -1, 1] (clipped), ψ = x > 2 gives [-1, -1, 1]. At t = 0 the terms are
    # ψ(0) = -1; ψ(1) ∧ G{φ(0)} = ((-1) + 0)/2 = -0.5; ψ(2) ∧ G{φ(0), φ(1)} = (0 + (-0.5))/2
    # = -0.25, since G{1, -1} = -0.5. All non-positive: 1 - (2 · 1.5 · 1.25)^(1/3).
    x = {"x": np.array([1.0, -2.0, 3.0])}
    rho = sr.robustness("(x > 0) until (x > 2)", x, "agm")
    np.testing.assert_allclose(rho, [1 - 3.75 ** (1 / 3), 1 - math.sqrt(3), 1.0])


def test_agm_tells_apart_what_classical_does_not() -> None:
    """The papers' point: equal worst cases, different ways of satisfying the spec."""
    once = {"x": np.array([0.1, 0.1, 0.1])}
    always = {"x": np.array([0.1, 0.9, 0.9])}
    assert sr.robustness("G(x > 0)", once)[0] == sr.robustness("G(x > 0)", always)[0]
    assert sr.robustness("G(x > 0)", once, "agm")[0] == pytest.approx(0.1)
    assert sr.robustness("G(x > 0)", always, "agm")[0] == pytest.approx(
        (1.1 * 1.9 * 1.9) ** (1 / 3) - 1
    )


def test_cumulative_worked_values() -> None:
    x = {"x": np.array([1.0, -2.0, 3.0])}
    # F sums each part: ρ⁺ = 1 + 0 + 3, ρ⁻ = 0 - 2 + 0 at t = 0
    np.testing.assert_array_equal(sr.robustness("F(x > 0)", x, POSITIVE), [4.0, 3.0, 3.0])
    np.testing.assert_array_equal(sr.robustness("F(x > 0)", x, NEGATIVE), [-2.0, -2.0, 0.0])
    np.testing.assert_array_equal(sr.robustness("F(x > 0)", x, "cumulative"), [4.0, 3.0, 3.0])
    # G takes the min of each part: ρ⁺ = 0 and ρ⁻ = -2 at t = 0, as classical robustness
    np.testing.assert_array_equal(sr.robustness("G(x > 0)", x, "cumulative"), [-2.0, -2.0, 3.0])
    # until at t = 0: τ = 0 gives ψ's parts (0, -1); τ = 1, min((0, -4), (1, 0)) = (0, -4);
    # τ = 2, min((1, 0), (0, -2)) = (0, -2); summed, (0, -7)
    np.testing.assert_array_equal(
        sr.robustness("(x > 0) until (x > 2)", x, "cumulative"), [-7.0, -6.0, 1.0]
    )
    # an empty window: F is false, (0, -inf); its negation (+inf, 0)
    empty = "F[5,6](x > 0)"
    np.testing.assert_array_equal(sr.robustness(empty, x, "cumulative"), [-math.inf] * 3)
    np.testing.assert_array_equal(sr.robustness(f"not {empty}", x, "cumulative"), [math.inf] * 3)


# -- against the loop reference ------------------------------------------------------------------
@SETTINGS
@given(phi=formulas(max_leaves=5), trace=traces(max_length=10), scale=st.sampled_from([1.0, 0.5]))
def test_agm_matches_the_definition(phi: Formula, trace: dict, scale: float) -> None:
    ours = sr.robustness(phi, trace, sr.AGM(scale=scale))
    np.testing.assert_allclose(
        ours, reference_means.agm_all(phi, trace, scale=scale), rtol=1e-9, atol=1e-12
    )


@SETTINGS
@given(phi=formulas(max_leaves=5), trace=traces(max_length=10))
def test_cumulative_matches_the_definition(phi: Formula, trace: dict) -> None:
    expected = reference_means.cumulative_all(phi, trace)
    positive, negative = expected[:, 0], expected[:, 1]
    np.testing.assert_allclose(sr.robustness(phi, trace, POSITIVE), positive, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(sr.robustness(phi, trace, NEGATIVE), negative, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(
        sr.robustness(phi, trace, "cumulative"),
        np.where(positive > 0, positive, negative),
        rtol=1e-9,
        atol=1e-9,
    )


# -- the properties --------------------------------------------------------------------------------
@SETTINGS
@given(phi=formulas(), trace=traces())
def test_agm_is_bounded_and_has_the_sign_of_classical(phi: Formula, trace: dict) -> None:
    ours = sr.robustness(phi, trace, "agm")
    classical = sr.robustness(phi, trace)
    assert np.all((ours >= -1) & (ours <= 1))
    # Where classical robustness is 0 the two may differ (AGM's ∨ of 0 and -0.5 is negative);
    # elsewhere ρ > 0 ⇒ AGM > 0 and ρ < 0 ⇒ AGM < 0, by induction over the formula. Tiny
    # margins are left out: a geometric mean of values near 1e-308 underflows to 0.
    clear = np.abs(classical) > 1e-100
    np.testing.assert_array_equal(np.sign(ours[clear]), np.sign(classical[clear]))


@SETTINGS
@given(phi=formulas(), trace=traces())
def test_cumulative_bounds_classical_from_both_sides(phi: Formula, trace: dict) -> None:
    """ρ⁺ ≥ [ρ]₊ ≥ 0 ≥ [ρ]₋ ≥ ρ⁻: sums over a window are at least as extreme as its max."""
    classical = sr.robustness(phi, trace)
    positive, negative = sr.robustness(phi, trace, POSITIVE), sr.robustness(phi, trace, NEGATIVE)
    upper, lower = np.maximum(classical, 0), np.minimum(classical, 0)
    assert np.all((positive >= upper) | np.isclose(positive, upper, rtol=1e-9, atol=0))
    assert np.all((negative <= lower) | np.isclose(negative, lower, rtol=1e-9, atol=0))


@SETTINGS
@given(phi=no_sums, trace=traces())
def test_cumulative_without_sums_is_classical_split_in_two(phi: Formula, trace: dict) -> None:
    classical = sr.robustness(phi, trace)
    np.testing.assert_array_equal(sr.robustness(phi, trace, POSITIVE), np.maximum(classical, 0))
    np.testing.assert_array_equal(sr.robustness(phi, trace, NEGATIVE), np.minimum(classical, 0))
    np.testing.assert_array_equal(sr.robustness(phi, trace, "cumulative"), classical)


@SETTINGS
@given(phi=negation_normal, trace=traces())
def test_cumulative_sign_is_satisfaction_in_negation_normal_form(phi: Formula, trace: dict) -> None:
    """No F or U under a negation: ρ⁺ > 0 exactly where classical ρ > 0 (the soundness claim)."""
    classical = sr.robustness(phi, trace)
    np.testing.assert_array_equal(sr.robustness(phi, trace, POSITIVE) > 0, classical > 0)
    signed = sr.robustness(phi, trace, "cumulative")
    nonzero = classical != 0
    np.testing.assert_array_equal(np.sign(signed[nonzero]), np.sign(classical[nonzero]))


def test_cumulative_sign_can_disagree_under_a_negated_eventually() -> None:
    """Documented limit: ¬F sums violations, so one violation anywhere makes ρ⁺(¬F φ) > 0."""
    x = {"x": np.array([1.0, -1.0])}
    assert sr.robustness("not F(x > 0)", x)[0] == -1.0  # violated: x > 0 at step 0
    assert sr.robustness("not F(x > 0)", x, POSITIVE)[0] == 1.0


# -- everywhere a semantics is used ----------------------------------------------------------------
@pytest.mark.parametrize("semantics", ["agm", "cumulative"])
def test_batch_axes_and_vector_signals(semantics: str) -> None:
    rng = np.random.default_rng(3)
    spec = "G[0,3](norm(v) < 1.5 and F[0,2](a > 0)) until[1,4] (a > 1)"
    trace = {"v": rng.normal(size=(2, 3, 9, 2)), "a": rng.normal(size=(2, 3, 9))}
    together = sr.robustness(spec, trace, semantics)
    assert together.shape == (2, 3, 9)
    for i in range(2):
        for j in range(3):
            alone = {name: values[i, j] for name, values in trace.items()}
            np.testing.assert_array_equal(together[i, j], sr.robustness(spec, alone, semantics))


@pytest.mark.parametrize("semantics", ["agm", "cumulative"])
def test_shapers_take_the_new_semantics(semantics: str) -> None:
    x = {"x": np.array([0.3, -0.2, 0.1, 0.4, 0.0])}
    spec = "G(F[0,2](x > 0) & abs(x) < 0.35)"
    bhnr = sr.BHNR(spec, semantics, terminal_reward=-1.0)
    rewards = bhnr.rewards(x)
    np.testing.assert_array_equal(
        rewards, sr.robustness("F[0,2](x > 0) & abs(x) < 0.35", x, semantics)
    )
    assert semantics in repr(bhnr)
    assert bhnr.resolve_terminal_reward() == -1.0
    past = sr.PastWindowRobustness(spec, window=2, semantics=semantics, terminal_reward=-1.0)
    episode = sr.EpisodeRobustness(spec, semantics)
    for shaper in (past, episode):
        assert shaper.plan.algebra == sr.compile_formula(spec, semantics).algebra
    # ⊥ is -1 (AGM) or -inf (cumulative): ending early could pay, so "worst" is refused
    with pytest.raises(SemanticsError, match="terminal_reward='worst'"):
        sr.BHNR(spec, semantics).resolve_terminal_reward()


def test_cumulative_rewards_stay_finite() -> None:
    shaper = sr.BHNR("G(F[2,3](x > 0))", "cumulative", terminal_reward=-5.0, nonfinite_reward=-9.0)
    rewards = shaper.rewards({"x": np.array([1.0, -1.0, 2.0, 1.0])})
    # the last two steps' windows lie past the end: F is (0, -inf) there
    np.testing.assert_array_equal(rewards, [3.0, 1.0, -9.0, -9.0])


def test_names_objects_and_errors() -> None:
    assert sr.compile_formula("x > 0", "agm").algebra == sr.AGM()
    assert sr.compile_formula("x > 0", "cumulative").algebra == sr.Cumulative()
    assert sr.AGM(2.0) != sr.AGM()
    assert hash(sr.Cumulative()) == hash(sr.Cumulative("signed"))
    with pytest.raises(SemanticsError, match="positive, finite scale"):
        sr.AGM(scale=0.0)
    with pytest.raises(SemanticsError, match="part must be one of signed, positive, negative"):
        sr.Cumulative(part="sum")
    with pytest.raises(SemanticsError, match="'agm', 'cumulative'"):
        sr.robustness("x > 0", {"x": np.zeros(2)}, "agn")


@dataclass(frozen=True, slots=True, repr=False)
class Tomorrow(Formula):
    """A node type the two semantics do not know (as a newly added operator would be)."""

    arg: Formula

    def children(self) -> tuple[Formula, ...]:
        return (self.arg,)

    def __str__(self) -> str:
        return f"tomorrow({self.arg})"


@pytest.mark.parametrize("semantics", ["agm", "cumulative"])
def test_an_operator_they_do_not_define_is_refused_by_name(semantics: str) -> None:
    phi = sr.G(And(sr.parse("x > 0"), Tomorrow(sr.parse("x > 1"))))
    with pytest.raises(
        SemanticsError,
        match=f"the {semantics} semantics does not define the "
        r"Tomorrow operator \(in 'tomorrow\(x > 1\)'\)",
    ):
        sr.compile_formula(phi, semantics)


def test_cli_semantics(tmp_path) -> None:
    from stlreward.cli.main import main

    path = tmp_path / "t.csv"
    path.write_text("x\n1\n-2\n3\n")
    out = tmp_path / "out.csv"
    for semantics in ("agm", "cumulative"):
        args = ["robustness", "F(x > 0)", str(path), "--semantics", semantics, "-o", str(out)]
        assert main(args) == 0
        values = [float(line.split(",")[2]) for line in out.read_text().splitlines()[1:]]
        np.testing.assert_array_equal(
            values, sr.robustness("F(x > 0)", {"x": np.array([1.0, -2.0, 3.0])}, semantics)
        )
