"""Many independent agents in one process: stacked networks, per-agent clipping and randomness.

The vectorised learners (:mod:`stlreward.learners.dqn`, :mod:`stlreward.learners.ppo`) train S
agents in lock-step, one per seed. Each agent's network is a slice of stacked parameters, so one
batched matrix product runs every agent's forward pass and one ``backward`` of the *sum* of the
agents' losses gives each agent exactly the gradient of its own loss (the sum's derivative with
respect to each term is 1, so a NaN in one agent's loss never reaches another's gradient).
Adam is elementwise, so one optimizer over stacked parameters is S independent Adams that share
a step count — which lock-step training gives them anyway; :class:`BatchedAdam` keeps one step
count per agent, so that a step can leave some agents out (as PPO's ``target_kl`` does).
Gradient-norm clipping is the one step that is not elementwise: :func:`clip_grad_norm_per_agent`
clips each agent by its own norm, never across agents.

We write the stacked MLP by hand rather than with ``torch.func.stack_module_state`` + ``vmap``
because batched products over ``(S, in, out)`` weights are the same arithmetic without functorch's
per-call overhead, which dominates networks this small (64×64 on 4 inputs), and because the
parameters stay ordinary leaf tensors that ``torch.optim.Adam`` and ``state_dict`` handle as usual.

Example:
    >>> import torch
    >>> from stlreward.learners.batched import BatchedMLP
    >>> nets = BatchedMLP([4, 64, 64, 2], seeds=[0, 1, 2])
    >>> nets(torch.zeros(3, 5, 4)).shape          # (agents, batch, outputs)
    torch.Size([3, 5, 2])
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Literal

import numpy as np
import torch
from numpy.typing import ArrayLike, NDArray

from stlreward.errors import STLError

__all__ = [
    "AgentStreams",
    "BatchedAdam",
    "BatchedMLP",
    "LearnerError",
    "clip_grad_norm_per_agent",
    "denormals_flushed",
    "derived_seeds",
]


class LearnerError(STLError, ValueError):
    """A vectorised learner cannot be built or run as asked (bad settings or inputs)."""


Activation = Callable[[torch.Tensor], torch.Tensor]


class BatchedMLP(torch.nn.Module):
    """S independent MLPs with the same layer sizes, as stacked parameters.

    Layer l has ``weights[l]`` of shape ``(S, in, out)`` and ``biases[l]`` of shape
    ``(S, 1, out)``; ``forward`` maps ``(S, B, in)`` to ``(S, B, out)`` with the activation
    between layers (not after the last).

    Args:
        sizes: layer widths, inputs first, outputs last (e.g. ``[4, 64, 64, 2]``).
        seeds: one seed per agent; agent k's initial weights depend on ``seeds[k]`` only.
        activation: between layers (default ReLU).
        gains: None for PyTorch's default ``nn.Linear`` initialisation (what SB3's DQN uses);
            else one orthogonal-initialisation gain per layer with zero biases (SB3's
            ``ortho_init``, what its PPO uses).

    Raises:
        LearnerError: fewer than two sizes, a size below 1, no seeds, or a gain per layer
            missing.
    """

    def __init__(
        self,
        sizes: Sequence[int],
        seeds: Sequence[int],
        activation: Activation = torch.relu,
        gains: Sequence[float] | None = None,
    ) -> None:
        super().__init__()
        if len(sizes) < 2 or min(sizes) < 1 or not seeds:
            raise LearnerError(
                f"need at least two positive layer sizes and one seed, received sizes "
                f"{list(sizes)} and {len(seeds)} seeds"
            )
        if gains is not None and len(gains) != len(sizes) - 1:
            raise LearnerError(f"need one gain per layer ({len(sizes) - 1}), received {gains}")
        self.sizes, self.activation = tuple(int(s) for s in sizes), activation
        # Applied to each layer's fresh output, so torch's in-place twin does (their gradients
        # read the result, not the input): a new 40 × 64 × 64 tensor costs as much as the op.
        self._activate = _IN_PLACE.get(activation, activation)
        agents = len(seeds)
        layers = list(zip(self.sizes[:-1], self.sizes[1:], strict=True))
        self.weights = torch.nn.ParameterList(
            [torch.nn.Parameter(torch.empty(agents, i, o)) for i, o in layers]
        )
        self.biases = torch.nn.ParameterList(
            [torch.nn.Parameter(torch.empty(agents, 1, o)) for _, o in layers]
        )
        # The (weight, bias) pairs as a plain tuple: iterating the ParameterLists costs a
        # string-keyed lookup per element, a tenth of a small network's forward pass.
        self._layers = tuple(zip(self.weights, self.biases, strict=True))
        with torch.no_grad():
            for agent, seed in enumerate(seeds):
                generator = torch.Generator().manual_seed(int(seed))
                for layer, (fan_in, fan_out) in enumerate(layers):
                    # Drawn as nn.Linear stores it, (out, in), so that the same generator
                    # state gives the same numbers as torch's own initialisation.
                    weight = torch.empty(fan_out, fan_in)
                    bias = torch.empty(fan_out)
                    if gains is None:  # nn.Linear.reset_parameters, in closed form
                        bound = 1.0 / math.sqrt(fan_in)
                        torch.nn.init.uniform_(weight, -bound, bound, generator=generator)
                        torch.nn.init.uniform_(bias, -bound, bound, generator=generator)
                    else:
                        torch.nn.init.orthogonal_(weight, gain=gains[layer], generator=generator)
                        bias.zero_()
                    self.weights[layer][agent] = weight.T
                    self.biases[layer][agent, 0] = bias

    @property
    def agents(self) -> int:
        """S, the number of agents."""
        return int(self.weights[0].shape[0])

    def forward(self, inputs: torch.Tensor) -> torch.Tensor:
        """``(S, B, in)`` to ``(S, B, out)``: every agent's network on its own batch."""
        x = inputs
        for weight, bias in self._layers[:-1]:
            x = self._activate(_affine(x, weight, bias))
        weight, bias = self._layers[-1]
        return _affine(x, weight, bias)

    def forward_numpy(self, inputs: ArrayLike) -> NDArray[np.float32]:
        """:meth:`forward` without gradient, computed in NumPy on views of the parameters.

        For the small calls of acting (one observation per agent per step), where NumPy's
        stacked ``matmul`` costs far less per call than torch's operator dispatch (40 agents,
        4-64-64-2: about 110 against 250-350 µs). Each agent's product is its own, so an
        agent's actions still do not depend on the others beside it. An activation other than
        ReLU or tanh runs :meth:`forward` instead.
        """
        x = np.asarray(inputs, dtype=np.float32)
        activate = _NUMPY_IN_PLACE.get(self.activation)
        if activate is None:
            with torch.no_grad():
                result: NDArray[np.float32] = self(torch.from_numpy(x)).numpy()
            return result
        last = len(self._layers) - 1
        for layer, (weight, bias) in enumerate(self._layers):
            # views, not copies: the optimizer and copy_agents_ update the parameters in place
            x = np.matmul(x, weight.detach().numpy())
            x += bias.detach().numpy()
            if layer < last:
                activate(x)
        return x

    def copy_agents_(self, source: BatchedMLP, agents: torch.Tensor | slice | None = None) -> None:
        """Copy the parameters of ``agents`` (default: all) from ``source`` (e.g. a target net)."""
        index = slice(None) if agents is None else agents
        with torch.no_grad():
            for mine, theirs in zip(self.parameters(), source.parameters(), strict=True):
                mine[index] = theirs[index]

    def load_linear_(self, agent: int, linears: Iterable[torch.nn.Linear]) -> None:
        """Set agent ``agent``'s layers from ``nn.Linear`` modules (e.g. an SB3 network's)."""
        with torch.no_grad():
            for layer, linear in enumerate(linears):
                self.weights[layer][agent] = linear.weight.T
                self.biases[layer][agent, 0] = linear.bias


_IN_PLACE: dict[Activation, Activation] = {torch.relu: torch.relu_, torch.tanh: torch.tanh_}
_NUMPY_IN_PLACE: dict[Activation, Callable[[NDArray[np.float32]], object]] = {
    torch.relu: lambda x: np.maximum(x, 0, out=x),
    torch.tanh: lambda x: np.tanh(x, out=x),
}


@contextlib.contextmanager
def denormals_flushed() -> Iterator[None]:
    """Run the block with subnormal floats flushed to zero (``torch.set_flush_denormal``),
    then restore the previous mode.

    Adam's second moments of rarely-moving weights and the squares of tiny gradients fall
    below float32's smallest normal number (about 1.2e-38), and arithmetic on subnormals is
    many times slower on x86 CPUs: in the cart-pole study (40 agents), the fused Adam step took
    6.7 s of CPU with them and 1.2 s without over 10k env steps. Values that small change no
    update (Adam divides by ``sqrt(v) + 1e-8``); TensorFlow flushes them by default on CPUs.
    The mode is per thread and covers NumPy's arithmetic in the block too.
    """
    was = _flushing_denormals()
    torch.set_flush_denormal(True)
    try:
        yield
    finally:
        torch.set_flush_denormal(was)


def _flushing_denormals() -> bool:
    """Whether subnormals are flushed now (torch has a setter, no getter): a subnormal
    halved is zero only when they are."""
    return bool((torch.tensor([1e-39], dtype=torch.float32) * 0.5).item() == 0.0)


def _affine(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
    """``x @ weight + bias`` per agent. Not ``baddbmm(bias, x, weight)``: its broadcast of the
    ``(S, 1, out)`` bias costs a third of the product at these sizes, an in-place add of the
    product's fresh output far less (neither gradient reads the product's value).

    A layer of one output (a value head) is a matrix-vector product, for which torch's CPU
    ``bmm`` takes one kernel when S = 1 and another when S > 1, and the two round differently
    (up to 1e-5 on a value): an agent's run would depend on how many agents share its batch.
    Its weight is therefore padded to two columns, a product every S computes with the same
    kernel, and the padding's column dropped (its gradient is zero, so the weight's is exact).
    """
    if weight.shape[-1] == 1:
        product = torch.bmm(x, torch.cat((weight, torch.zeros_like(weight)), dim=-1))[..., :1]
        return product + bias
    return torch.bmm(x, weight).add_(bias)


def clip_grad_norm_per_agent(
    parameters: Iterable[torch.nn.Parameter], max_norm: float
) -> torch.Tensor:
    """Clip each agent's gradient to norm ``max_norm``, as ``clip_grad_norm_`` does for one.

    Agent k's norm is the 2-norm over slice k of every parameter's gradient (parameters are
    stacked on their first axis). Its gradients are scaled by ``min(1, max_norm / (norm +
    1e-6))``, torch's own rule, so each agent gets what ``torch.nn.utils.clip_grad_norm_``
    would give its network alone.

    Returns:
        The agents' gradient norms before clipping, shape ``(S,)``.
    """
    grads = [p.grad for p in parameters if p.grad is not None]
    # Summed parameter by parameter, not as torch.stack(...).sum(0): that reduction's order
    # depends on S (contiguous for one agent, strided for several), so an agent's norm, and
    # with it its whole run, would change in the last bits with the agents beside it.
    # (each row's norm reduced in one op, without the squared gradient as a temporary)
    squares = torch.zeros(())
    for grad in grads:
        squares = squares + torch.linalg.vector_norm(grad.flatten(1), dim=1).square()
    norms = squares.sqrt()
    scale = (max_norm / (norms + 1e-6)).clamp(max=1.0)
    for grad in grads:
        grad.mul_(scale.view(-1, *([1] * (grad.dim() - 1))))
    return norms


EnvSeeding = Literal["independent", "offset"]
"""How an agent's sub-environments are seeded from its seed (:func:`sub_env_seeds`)."""


def sub_env_seeds(seed: int, n_envs: int, scheme: EnvSeeding = "independent") -> list[int]:
    """The first-reset seeds of one agent's ``n_envs`` sub-environments.

    ``"offset"`` is SB3's ``make_vec_env(seed=seed)``: sub-env j gets ``seed + j``. Agents
    whose seeds are closer than ``n_envs`` then share most of their env streams (seed 70's
    sub-env 1 is seed 71's sub-env 0), so their runs are not independent draws.
    ``"independent"`` gives sub-env j the seed of child j of ``SeedSequence(seed)``: streams of
    their own per agent, and, each at or above 2**63, apart from any evaluation or validation
    episode seeded with a smaller integer. Two agents' streams coincide only if two 63-bit
    hashes do.

    Example:
        >>> sub_env_seeds(70, 3, "offset")
        [70, 71, 72]
        >>> set(sub_env_seeds(70, 128)) & set(sub_env_seeds(71, 128))
        set()
    """
    if scheme == "offset":
        return [seed + j for j in range(n_envs)]
    if scheme != "independent":
        raise LearnerError(f"env seeding must be 'independent' or 'offset', received {scheme!r}")
    children = np.random.SeedSequence(int(seed)).spawn(n_envs)
    return [int(child.generate_state(1, np.uint64)[0]) | 1 << 63 for child in children]


def derived_seeds(seed: int, count: int) -> list[int]:
    """``count`` independent seeds from one (networks, noise, minibatch order, ...)."""
    return [int(s) for s in np.random.SeedSequence(int(seed)).generate_state(count)]


class AgentStreams:
    """Independent random numbers for S agents, drawn in chunks.

    Agent k's numbers come from ``numpy.random.default_rng(seeds[k])`` in order, whoever else
    shares the batch, so its run does not depend on the other agents. A seed may be a sequence
    of integers (``[seed, purpose]``), to keep an agent's streams for different purposes apart.
    Drawing a chunk per agent at a time keeps the per-step cost of S generators off the
    training loop. Uniform and normal numbers come from separate chunks of the same generator;
    since every agent draws the same counts in the same order, agent k's numbers still depend
    on ``seeds[k]`` only.

    Example:
        >>> a = AgentStreams([7, 8]).uniform(3)
        >>> b = AgentStreams([7]).uniform(3)
        >>> bool((a[0] == b[0]).all())   # agent 0's stream ignores agent 1
        True
    """

    def __init__(self, seeds: Sequence[int | Sequence[int]], chunk: int = 4096) -> None:
        self._generators = [np.random.default_rng(seed) for seed in seeds]
        self._chunk = chunk
        # One pool per kind of number: (numbers not yet handed out, shape (S, n); next column).
        self._pools: dict[str, tuple[NDArray[np.float64], int]] = {}

    def uniform(self, count: int) -> NDArray[np.float64]:
        """The next ``count`` numbers in [0, 1) of every agent: shape ``(S, count)``."""
        return self._take("random", count)

    def normal(self, count: int) -> NDArray[np.float64]:
        """The next ``count`` standard normal numbers of every agent: shape ``(S, count)``."""
        return self._take("standard_normal", count)

    def integers(self, high: NDArray[np.integer] | int, count: int) -> NDArray[np.int64]:
        """``count`` integers per agent, uniform in ``[0, high)`` (``high`` per agent or one)."""
        bound = np.broadcast_to(np.asarray(high), (len(self._generators),))[:, None]
        drawn: NDArray[np.int64] = (self.uniform(count) * bound).astype(np.int64)
        clipped: NDArray[np.int64] = np.minimum(drawn, bound - 1)
        return clipped

    def permutations(self, count: int) -> NDArray[np.int64]:
        """A uniform random permutation of ``range(count)`` per agent: shape ``(S, count)``.

        The order of ``count`` uniform numbers (ties have probability zero), as one vectorised
        sort rather than S calls of ``Generator.permutation``.
        """
        order: NDArray[np.int64] = np.argsort(self.uniform(count), axis=1, kind="stable")
        return order

    def _take(self, kind: str, count: int) -> NDArray[np.float64]:
        pool, start = self._pools.get(kind, (np.empty((len(self._generators), 0)), 0))
        if start + count > pool.shape[1]:
            size = max(self._chunk, count)
            fresh = np.stack([getattr(g, kind)(size) for g in self._generators])
            pool, start = np.concatenate([pool[:, start:], fresh], axis=1), 0
        self._pools[kind] = (pool, start + count)
        return pool[:, start : start + count]


class BatchedAdam:
    """``torch.optim.Adam`` for parameters stacked on a first axis of S agents, agent by agent.

    The same arithmetic as torch's Adam (single-tensor path) with one step count per agent, so
    that :meth:`step` can leave some agents out (an agent stopped by ``target_kl`` keeps its
    parameters, moments and step count, as if it had not been asked).

    Args:
        parameters: tensors of shape ``(S, ...)``.
        lr: step size.
        betas: moment decay rates.
        eps: added to the denominator.
    """

    def __init__(
        self,
        parameters: Sequence[torch.nn.Parameter],
        lr: float,
        betas: tuple[float, float] = (0.9, 0.999),
        eps: float = 1e-8,
    ) -> None:
        self.parameters = list(parameters)
        self.lr, self.betas, self.eps = lr, betas, eps
        agents = self.parameters[0].shape[0]
        self.steps = torch.zeros(agents, dtype=torch.float64)
        self.exp_avg = [torch.zeros_like(p) for p in self.parameters]
        self.exp_avg_sq = [torch.zeros_like(p) for p in self.parameters]

    def zero_grad(self) -> None:
        """Forget the parameters' gradients."""
        for p in self.parameters:
            p.grad = None

    @torch.no_grad()
    def step(self, active: torch.Tensor | None = None) -> None:
        """One Adam step for the ``active`` agents (boolean ``(S,)``; default: all)."""
        beta1, beta2 = self.betas
        steps = self.steps + (1 if active is None else active.to(torch.float64))
        # Per agent, in float64 as torch computes them from its Python-float step count.
        step_size = (self.lr / (1 - beta1**steps)).to(torch.float32)
        correction2_sqrt = ((1 - beta2**steps) ** 0.5).to(torch.float32)
        params: list[torch.Tensor] = [p for p in self.parameters if p.grad is not None]
        grads = [p.grad for p in params if p.grad is not None]
        index = [i for i, p in enumerate(self.parameters) if p.grad is not None]
        exp_avg, exp_avg_sq = [self.exp_avg[i] for i in index], [self.exp_avg_sq[i] for i in index]
        frozen = None if active is None else [t.clone() for t in (*params, *exp_avg, *exp_avg_sq)]
        # torch's Adam, one fused call per operation over all parameters (Python overhead,
        # not arithmetic, is the cost of networks this small).
        shapes = [(-1,) + (1,) * (p.dim() - 1) for p in params]
        torch._foreach_lerp_(exp_avg, grads, 1 - beta1)
        torch._foreach_mul_(exp_avg_sq, beta2)
        torch._foreach_addcmul_(exp_avg_sq, grads, grads, value=1 - beta2)
        denom = torch._foreach_sqrt(exp_avg_sq)
        torch._foreach_div_(denom, [correction2_sqrt.view(shape) for shape in shapes])
        torch._foreach_add_(denom, self.eps)
        update = list(torch._foreach_div(exp_avg, denom))
        torch._foreach_mul_(update, [step_size.view(shape) for shape in shapes])
        torch._foreach_sub_(params, update)
        if active is not None and frozen is not None:  # the others keep what they had
            for tensor, old, shape in zip(
                (*params, *exp_avg, *exp_avg_sq), frozen, shapes * 3, strict=True
            ):
                tensor.copy_(torch.where(active.view(shape), tensor, old))
        self.steps = steps
