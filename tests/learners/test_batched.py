"""The stacked networks equal one network per agent; clipping and randomness stay per agent."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from stlreward.learners.batched import (
    AgentStreams,
    BatchedMLP,
    LearnerError,
    clip_grad_norm_per_agent,
    denormals_flushed,
)


def _linear_stack(sizes: list[int], seed: int) -> list[torch.nn.Linear]:
    torch.manual_seed(seed)
    return [torch.nn.Linear(i, o) for i, o in zip(sizes[:-1], sizes[1:], strict=True)]


def test_default_init_matches_nn_linear_drawn_from_the_same_seed() -> None:
    nets = BatchedMLP([4, 8, 3], seeds=[5, 9])
    for agent, seed in enumerate([5, 9]):
        generator = torch.Generator().manual_seed(seed)
        for layer, (i, o) in enumerate([(4, 8), (8, 3)]):
            bound = 1 / np.sqrt(i)
            weight = torch.empty(o, i).uniform_(-bound, bound, generator=generator)
            bias = torch.empty(o).uniform_(-bound, bound, generator=generator)
            assert torch.equal(nets.weights[layer][agent], weight.T)
            assert torch.equal(nets.biases[layer][agent, 0], bias)


def test_forward_equals_each_agents_own_network() -> None:
    sizes = [4, 16, 16, 2]
    nets = BatchedMLP(sizes, seeds=[0, 1, 2])
    references = [_linear_stack(sizes, seed) for seed in (10, 11, 12)]
    for agent, linears in enumerate(references):
        nets.load_linear_(agent, linears)
    inputs = torch.randn(3, 7, 4)
    out = nets(inputs)
    for agent, linears in enumerate(references):
        x = inputs[agent]
        for k, linear in enumerate(linears):
            x = linear(x)
            if k < len(linears) - 1:
                x = torch.relu(x)
        torch.testing.assert_close(out[agent], x)


@pytest.mark.parametrize(
    "activation", [torch.relu, torch.tanh, torch.nn.functional.silu], ids=["relu", "tanh", "other"]
)
def test_numpy_forward_equals_forward_and_follows_in_place_updates(activation) -> None:
    nets = BatchedMLP([4, 16, 16, 3], seeds=[0, 1, 2], activation=activation)
    inputs = np.random.default_rng(0).normal(size=(3, 5, 4)).astype(np.float32)

    def check() -> None:
        with torch.no_grad():
            expected = nets(torch.from_numpy(inputs)).numpy()
        np.testing.assert_allclose(nets.forward_numpy(inputs), expected, rtol=1e-5, atol=1e-6)

    check()
    optimizer = torch.optim.Adam(nets.parameters(), lr=0.1)
    nets(torch.from_numpy(inputs)).square().sum().backward()
    optimizer.step()  # in place: the NumPy views must see the new weights
    check()
    nets.copy_agents_(BatchedMLP([4, 16, 16, 3], seeds=[7, 8, 9], activation=activation))
    check()


def test_denormals_are_flushed_in_the_block_and_the_mode_restored_after() -> None:
    subnormal = torch.tensor([1e-39], dtype=torch.float32)
    for before in (False, True):
        torch.set_flush_denormal(before)
        try:
            with denormals_flushed():
                assert (subnormal * 0.5).item() == 0.0
                assert np.float32(1e-39) * np.float32(0.5) == 0.0  # NumPy's arithmetic too
            assert ((subnormal * 0.5).item() == 0.0) == before
        finally:
            torch.set_flush_denormal(False)


def test_orthogonal_init_has_the_gain_and_zero_bias() -> None:
    nets = BatchedMLP([6, 6, 1], seeds=[3], gains=[np.sqrt(2), 0.01])
    weight = nets.weights[0][0]
    torch.testing.assert_close(weight.T @ weight, 2.0 * torch.eye(6), atol=1e-5, rtol=0)
    assert torch.count_nonzero(nets.biases[0]) == 0


def test_agents_depend_on_their_own_seed_only() -> None:
    alone = BatchedMLP([4, 8, 2], seeds=[42])
    shared = BatchedMLP([4, 8, 2], seeds=[7, 42])
    for a, b in zip(alone.parameters(), shared.parameters(), strict=True):
        assert torch.equal(a[0], b[1])


def test_clipping_per_agent_equals_torch_clip_of_each_network() -> None:
    sizes = [3, 5, 2]
    nets = BatchedMLP(sizes, seeds=[0, 1])
    inputs = torch.randn(2, 4, 3) * torch.tensor([1.0, 100.0]).view(2, 1, 1)
    nets(inputs).pow(2).sum().backward()
    expected = []
    for agent in range(2):
        linears = [torch.nn.Linear(i, o) for i, o in zip(sizes[:-1], sizes[1:], strict=True)]
        for layer, linear in enumerate(linears):
            linear.weight.data = nets.weights[layer][agent].detach().T.clone()
            linear.bias.data = nets.biases[layer][agent, 0].detach().clone()
        x = inputs[agent]
        x = linears[1](torch.relu(linears[0](x)))
        x.pow(2).sum().backward()
        params = [p for linear in linears for p in (linear.weight, linear.bias)]
        torch.nn.utils.clip_grad_norm_(params, 0.5)
        expected.append([p.grad for p in params])
    norms = clip_grad_norm_per_agent(nets.parameters(), 0.5)
    assert norms.shape == (2,)
    for agent in range(2):
        for layer in range(2):
            torch.testing.assert_close(
                nets.weights[layer].grad[agent], expected[agent][2 * layer].T
            )
            torch.testing.assert_close(
                nets.biases[layer].grad[agent, 0], expected[agent][2 * layer + 1]
            )


def test_a_nan_gradient_in_one_agent_leaves_the_others_finite() -> None:
    nets = BatchedMLP([3, 4, 1], seeds=[0, 1])
    with torch.no_grad():
        nets.weights[0][0, 0, 0] = float("nan")
    nets(torch.ones(2, 2, 3)).sum().backward()
    clip_grad_norm_per_agent(nets.parameters(), 1.0)
    for p in nets.parameters():
        assert p.grad is not None
        assert torch.isfinite(p.grad[1]).all()


def test_streams_are_per_agent_and_chunk_boundaries_do_not_matter() -> None:
    small = AgentStreams([1, 2], chunk=3)
    drawn = np.concatenate([small.uniform(2) for _ in range(5)], axis=1)
    reference = np.stack([np.random.default_rng(s).random(10) for s in (1, 2)])
    np.testing.assert_array_equal(drawn, reference)
    ints = AgentStreams([1, 2]).integers(np.array([2, 5]), 1000)
    assert ints[0].max() == 1
    assert ints[1].max() == 4
    assert ints.min() == 0


def test_bad_sizes_are_refused() -> None:
    with pytest.raises(LearnerError, match="layer sizes"):
        BatchedMLP([4], seeds=[0])
    with pytest.raises(LearnerError, match="one gain per layer"):
        BatchedMLP([4, 2], seeds=[0], gains=[1.0, 1.0])


def test_clipping_of_an_agent_does_not_depend_on_the_agents_beside_it() -> None:
    """Regression: a norm summed with torch.stack(...).sum(0) changed in the last bits with S."""
    torch.manual_seed(0)
    for _ in range(5):
        alone = [torch.nn.Parameter(torch.zeros(1, 7, 5)) for _ in range(17)]
        shared = [torch.nn.Parameter(torch.zeros(3, 7, 5)) for _ in range(17)]
        for a, b in zip(alone, shared, strict=True):
            b.grad = torch.randn(3, 7, 5)
            a.grad = b.grad[1:2].clone()
        norms_alone = clip_grad_norm_per_agent(alone, 0.1)
        norms_shared = clip_grad_norm_per_agent(shared, 0.1)
        assert torch.equal(norms_alone[0], norms_shared[1])
        for a, b in zip(alone, shared, strict=True):
            assert a.grad is not None
            assert b.grad is not None
            assert torch.equal(a.grad[0], b.grad[1])


def test_normal_numbers_and_permutations_are_per_agent() -> None:
    streams = AgentStreams([4, 6], chunk=5)
    normals = np.concatenate([streams.normal(3) for _ in range(3)], axis=1)
    reference = np.stack([np.random.default_rng(s).standard_normal(9) for s in (4, 6)])
    np.testing.assert_array_equal(normals, reference)
    orders = AgentStreams([4, 6]).permutations(50)
    assert orders.shape == (2, 50)
    assert (np.sort(orders, axis=1) == np.arange(50)).all()
    assert not np.array_equal(orders[0], orders[1])
    np.testing.assert_array_equal(AgentStreams([6]).permutations(50)[0], orders[1])
