"""Stacked DDPG: the independent agents of a sweep updated together, as one batched network.

A sweep trains many agents with one architecture and one set of hyper-parameters, each with
its own seed, env settings, replay and curriculum. A :class:`StackGroup` makes the updates of
N such agents one update: every parameter gets a leading agent axis, each ``Linear`` becomes
a ``baddbmm`` over the stack, and the losses are each agent's own mean *summed* over agents
(so agent i's gradient is exactly its own). The aim is to amortise PyTorch's per-op
overhead, expected to dominate small updates on a GPU (not measured: no GPU was available).
On this project's 2-vCPU CPU it does not pay (MKL already runs one agent's matmuls near
peak): it measured 0.8× of the plain path in a real sweep, so it is opt-in
(``docs/decisions.md``, "Performance").

Everything else stays per agent and unchanged: each agent is a :class:`StackedDDPG` — a
:class:`rgsc.agents.DDPG` whose networks' parameters are *views* into the group's stacked
tensors, and whose one change is :meth:`StackedDDPG._learn`: instead of stepping its own
optimisers it hands its minibatch to the group and waits. Each agent runs its ordinary
training loop (any curriculum, PER, evaluations) in its own thread; when every live member
has handed in a minibatch, the last one to arrive makes the joint update for all. A member
that is evaluating simply makes the others wait: the process has one core's work either way.

**Same results as the plain path, bit for bit.** A layer runs as one ``baddbmm`` only where a
probe finds its slices bit-equal to ``nn.Linear``'s ``addmm`` for that shape and stack size
(:func:`_stacking_exact`), else per agent; Adam and the target update step each agent's rows
as separate tensors (:class:`_RowAdam`). So a stacked agent's weights are bit-identical to
the same agent trained alone, whoever shares its group, and a run's record does not depend
on which executor or grouping ran it. ``tests/test_stacked.py`` is the guard (whole training
runs and sweeps); on a platform where it fails, use the plain path (``stack=1``).

Constraints: members share their config's update hyper-parameters (checked on joining), and
all members start their updates together (they share Adam's step counter), so a group is
fixed when it is made; members only leave (when their run ends, or fails), and the group then
re-stacks the rest.
"""

from __future__ import annotations

import functools
import threading
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from rgsc.agents.ddpg import DDPG, DDPGConfig, fused_adam_kernel

#: Config fields that must agree within a group: they shape or drive the joint update.
SHARED_FIELDS = (
    "actor_lr",
    "critic_lr",
    "gamma",
    "tau",
    "batch_size",
    "hidden_sizes",
    "critic_weight_decay",
    "prioritized",
    "device",
)


class _StackedAddmm(torch.autograd.Function):
    """``c + x @ wᵀ`` over a stack, as one ``baddbmm``: ``x (N, B, in)``, ``w (N, out, in)``
    (``nn.Linear``'s layout), ``c (N, 1, out)`` (a bias) or ``(N, B, out)``.

    The backward is written out so that ``w``'s gradient comes straight out of one ``bmm``
    in ``w``'s own layout; autograd's would compute it transposed and then copy it, which
    costs a fifth of the layer's time at (400, 300).
    """

    @staticmethod
    def forward(ctx: Any, c: torch.Tensor, x: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
        ctx.save_for_backward(x, w)
        ctx.bias = c.shape[1] == 1
        return torch.baddbmm(c, x, w.transpose(1, 2))

    @staticmethod
    def backward(ctx: Any, gy: torch.Tensor) -> tuple[torch.Tensor | None, ...]:
        x, w = ctx.saved_tensors
        gc = gx = gw = None
        if ctx.needs_input_grad[0]:
            gc = gy.sum(1, keepdim=True) if ctx.bias else gy
        if ctx.needs_input_grad[1]:
            gx = torch.bmm(gy, w)
        if ctx.needs_input_grad[2]:
            gw = torch.bmm(gy.transpose(1, 2), x)
        return gc, gx, gw


def _addmm_stacked(c: torch.Tensor, x: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
    return _StackedAddmm.apply(c, x, w)


def _addmm_each(c: torch.Tensor, x: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
    """The same as one ``addmm`` per agent, exactly as ``nn.Linear`` computes it."""
    cs = c.squeeze(1).unbind(0) if c.shape[1] == 1 else c.unbind(0)
    return torch.stack(
        [
            torch.addmm(ck, xk, wk.t())
            for ck, xk, wk in zip(cs, x.unbind(0), w.unbind(0), strict=True)
        ]
    )


@functools.cache
def _stacking_exact(n: int, batch: int, n_in: int, n_out: int, full_c: bool, device: str) -> bool:
    """Is a ``baddbmm`` slice bit-equal to ``addmm`` for this shape, forward and backward?

    BLAS picks kernels by shape (a matrix-vector product for one output, an outer product for
    one input; a batch of one may go to plain ``mm``), so this is a property of the shape and
    the stack's size, not of the data: it is probed once, on random data, per shape and size.
    Where it fails, that layer runs per agent (:func:`_addmm_each`), which is exact by
    construction; the big (400, 300) layers pass and stay stacked.
    """
    g = torch.Generator().manual_seed(0)

    def rand(*shape: int) -> torch.Tensor:
        return torch.randn(*shape, generator=g).to(device).requires_grad_()

    with torch.enable_grad():  # probed from wherever the shape first appears
        x, w = rand(n, batch, n_in), rand(n, n_out, n_in)
        c = rand(n, batch if full_c else 1, n_out)
        gy = torch.randn(n, batch, n_out, generator=g).to(device)
        y = _addmm_stacked(c, x, w)
        grads = torch.autograd.grad(y, (x, w, c), gy)
        y2 = _addmm_each(c, x, w)
        grads2 = torch.autograd.grad(y2, (x, w, c), gy)
    return torch.equal(y, y2) and all(torch.equal(a, b) for a, b in zip(grads, grads2, strict=True))


def _addmm(c: torch.Tensor, x: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
    n, batch, n_in = x.shape
    exact = _stacking_exact(n, batch, n_in, w.shape[1], c.shape[1] != 1, str(x.device))
    return (_addmm_stacked if exact else _addmm_each)(c, x, w)


def _linear(x: torch.Tensor, w: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """``nn.Linear`` over a stack: ``x (N, B, in)``, ``w (N, out, in)``, ``b (N, out)``."""
    return _addmm(b.unsqueeze(1), x, w)


def stacked_actor(p: Sequence[torch.Tensor], x, scale, offset) -> torch.Tensor:
    """:class:`rgsc.agents.policy.Actor`'s forward over stacked parameters ``p``."""
    n_hidden = len(p) // 2 - 1
    for k in range(n_hidden):
        x = torch.relu(_linear(x, p[2 * k], p[2 * k + 1]))
    return torch.addcmul(offset, scale, torch.tanh(_linear(x, p[-2], p[-1])))


def stacked_critic(p: Sequence[torch.Tensor], obs, act) -> torch.Tensor:
    """:class:`rgsc.agents.ddpg.Critic`'s forward over stacked parameters ``p``.

    Order as ``Critic.parameters()``: fc_obs (w, b), joint_h (w, b), joint_a (w), then the
    extra hidden layers (w, b), then out (w, b).
    """
    x = torch.relu(_linear(obs, p[0], p[1]))
    x = torch.relu(_addmm(_linear(x, p[2], p[3]), act, p[4]))
    for k in range(5, len(p) - 2, 2):
        x = torch.relu(_linear(x, p[k], p[k + 1]))
    return _linear(x, p[-2], p[-1])


def _rows(tensors: Sequence[torch.Tensor], n: int) -> list[torch.Tensor]:
    """Every agent's row of every stacked tensor, agent-major: what one agent alone has."""
    return [t.detach()[i] for i in range(n) for t in tensors]


class _RowAdam:
    """Adam over stacked parameters, stepped row by row: bit-equal to each agent's own Adam.

    Adam is elementwise, but a vectorised kernel treats the tail of a tensor differently
    from its body, so one fused step over a whole stack does not round like N separate
    steps. Handing the fused kernel each agent's rows as separate tensors does, and still
    costs one call: the call :class:`rgsc.agents.ddpg.FastAdam` (and
    ``torch.optim.Adam(fused=True)``) makes for one agent.
    """

    def __init__(self, params: list[torch.Tensor], n: int, lr: float, weight_decay: float):
        self.params, self.n = params, n
        self.lr, self.weight_decay = float(lr), float(weight_decay)
        self.exp_avg = [torch.zeros_like(p, memory_format=torch.contiguous_format) for p in params]
        self.exp_avg_sq = [
            torch.zeros_like(p, memory_format=torch.contiguous_format) for p in params
        ]
        # One step counter serves every row and parameter: members update in lockstep, so
        # their counts are always equal (an agent alone keeps one per parameter, with the
        # same value). Incrementing one scalar instead of N·P saves ~0.5 ms per update.
        self.step_count = torch.zeros((), dtype=torch.float32, device=params[0].device)
        self._bind()

    def _bind(self) -> None:
        self._p, self._m = _rows(self.params, self.n), _rows(self.exp_avg, self.n)
        self._v = _rows(self.exp_avg_sq, self.n)
        self._steps = [self.step_count] * len(self._p)

    def keep(self, params: list[torch.Tensor], keep: list[int]) -> None:
        """Re-home the state onto re-stacked ``params`` holding only rows ``keep``."""
        rows = torch.as_tensor(keep, dtype=torch.long, device=params[0].device)
        self.exp_avg = [m.index_select(0, rows) for m in self.exp_avg]
        self.exp_avg_sq = [v.index_select(0, rows) for v in self.exp_avg_sq]
        self.params, self.n = params, len(keep)
        self._bind()

    def zero_grad(self) -> None:
        for p in self.params:
            p.grad = None

    def step(self) -> None:
        grads = _rows([p.grad for p in self.params], self.n)
        self.step_count.add_(1)
        fused_adam_kernel(self._p, grads, self._m, self._v, self._steps, self.lr, self.weight_decay)


class _Stack:
    """The stacked tensors and optimisers of the current members (in row order)."""

    def __init__(self, members: list[DDPG], previous: _Stack | None = None, keep=None):
        a0 = members[0]
        c = a0.config
        n = len(members)
        self.n_actor = len(a0._actor_params)
        online = [
            torch.stack([m._online[j].detach() for m in members]) for j in range(len(a0._online))
        ]
        target = [
            torch.stack([m._target[j].detach() for m in members]) for j in range(len(a0._target))
        ]
        self.online = [t.requires_grad_() for t in online]
        self.target = target
        self.actor, self.critic = self.online[: self.n_actor], self.online[self.n_actor :]
        self.actor_t, self.critic_t = self.target[: self.n_actor], self.target[self.n_actor :]
        self.scale = torch.stack([m.actor.action_scale for m in members]).unsqueeze(1)
        self.offset = torch.stack([m.actor.action_offset for m in members]).unsqueeze(1)
        if previous is None:
            self.actor_opt = _RowAdam(self.actor, n, c.actor_lr, 0.0)
            self.critic_opt = _RowAdam(self.critic, n, c.critic_lr, c.critic_weight_decay)
        else:  # carry Adam's state over for the rows that stay
            self.actor_opt, self.critic_opt = previous.actor_opt, previous.critic_opt
            self.actor_opt.keep(self.actor, keep)
            self.critic_opt.keep(self.critic, keep)
        # Target updates row by row too (lerp is elementwise: same reason as _RowAdam).
        self._target_rows, self._online_rows = _rows(self.target, n), _rows(self.online, n)
        # Point every member's own parameters at its row: its nets now read the stack.
        for i, m in enumerate(members):
            for p, t in zip(m._online, self.online, strict=True):
                p.data = t.detach()[i]
            for p, t in zip(m._target, self.target, strict=True):
                p.data = t[i]

    def update(self, batches: list[Any], cfg: DDPGConfig) -> torch.Tensor:
        """One DDPG update of every member; returns the TD errors ``(N, B, 1)``."""
        o = torch.stack([b.obs for b in batches])
        a = torch.stack([b.actions for b in batches])
        r = torch.stack([b.rewards for b in batches])
        o2 = torch.stack([b.next_obs for b in batches])
        d = torch.stack([b.dones for b in batches])
        with torch.no_grad():
            q_next = stacked_critic(
                self.critic_t, o2, stacked_actor(self.actor_t, o2, self.scale, self.offset)
            )
            y = torch.addcmul(r, 1.0 - d, q_next, value=cfg.gamma)
        td = y - stacked_critic(self.critic, o, a)
        sq = td.square()
        if cfg.prioritized:
            sq = torch.stack([b.weights for b in batches]) * sq
        critic_loss = sq.mean(dim=(1, 2)).sum()  # Σ over agents of each agent's own mean
        self.critic_opt.zero_grad()
        critic_loss.backward()
        self.critic_opt.step()

        q = stacked_critic(self.critic, o, stacked_actor(self.actor, o, self.scale, self.offset))
        actor_loss = (-q).mean(dim=(1, 2)).sum()
        self.actor_opt.zero_grad()
        actor_loss.backward(inputs=self.actor)
        self.actor_opt.step()
        with torch.no_grad():
            torch._foreach_lerp_(self._target_rows, self._online_rows, cfg.tau)
        return td.detach()


class StackGroup:
    """``size`` DDPG agents whose updates are made together (see the module docstring).

    Members join by slot (``0 … size−1``) when they are built, hand in a minibatch per update
    (:meth:`submit`, from their own thread) and :meth:`leave` when their run ends. An update
    runs once every member still live has handed one in; until all ``size`` slots have
    joined, none runs.
    """

    def __init__(self, size: int):
        if isinstance(size, bool) or not isinstance(size, int | np.integer) or size < 1:
            raise ValueError(f"group size must be an integer >= 1, got {size!r}")
        self.size = int(size)
        self._cv = threading.Condition()
        self._members: dict[int, StackedDDPG] = {}
        self._live = set(range(self.size))
        self._pending: dict[int, Any] = {}
        self._results: dict[int, torch.Tensor] = {}
        self._generation = 0
        self._error: BaseException | None = None
        self._stack: _Stack | None = None
        self._order: list[int] = []  # slots in stack-row order
        self.updates = 0
        """Joint updates made."""

    def join(self, agent: StackedDDPG, slot: int) -> None:
        with self._cv:
            if not (0 <= slot < self.size) or slot in self._members or slot not in self._live:
                raise ValueError(f"slot {slot!r} is not free in a group of {self.size}")
            if self._stack is not None:
                raise RuntimeError("a stack group is fixed once updates have started")
            if self._members:
                ref = next(iter(self._members.values()))
                diff = [
                    f for f in SHARED_FIELDS if getattr(agent.config, f) != getattr(ref.config, f)
                ]
                if (agent.obs_dim, agent.act_dim) != (ref.obs_dim, ref.act_dim):
                    diff.append("obs/act dims")
                if diff:
                    raise ValueError(f"agent differs from its stack group in: {', '.join(diff)}")
            self._members[slot] = agent

    def submit(self, slot: int, batch: Any) -> torch.Tensor:
        """Hand in ``slot``'s minibatch; return its TD errors ``(B, 1)`` after the update."""
        with self._cv:
            self._raise_if_failed()
            if slot not in self._live:  # its optimiser state stayed with the group
                raise RuntimeError(f"slot {slot} has left its stack group and cannot train")
            self._pending[slot] = batch
            gen = self._generation
            self._maybe_update()
            while self._generation == gen and self._error is None:
                self._cv.wait()
            self._raise_if_failed()
            return self._results.pop(slot)

    def leave(self, slot: int) -> None:
        """``slot``'s run is over (done or failed): it keeps a private copy of its weights."""
        with self._cv:
            if slot not in self._live:
                return
            self._live.discard(slot)
            self._pending.pop(slot, None)
            member = self._members.get(slot)
            if self._stack is not None and member is not None and slot in self._order:
                try:
                    for p in (*member._online, *member._target):
                        p.data = p.data.clone()
                    keep = [i for i, s in enumerate(self._order) if s != slot]
                    self._order = [self._order[i] for i in keep]
                    if self._order:
                        members = [self._members[s] for s in self._order]
                        self._stack = _Stack(members, self._stack, keep)
                except BaseException as e:  # the others must not wait for ever
                    self._error = e
                    self._cv.notify_all()
                    raise
            if self._error is None:
                self._maybe_update()

    def _raise_if_failed(self) -> None:
        if self._error is not None:
            raise RuntimeError(f"the stack group's joint update failed: {self._error!r}")

    def _maybe_update(self) -> None:
        """Run the joint update if every live member has handed in (lock held)."""
        if not self._pending or set(self._pending) != self._live:
            return
        if not self._live.issubset(self._members):
            return  # someone has not joined yet
        try:
            if self._stack is None:
                self._order = sorted(self._live)
                self._stack = _Stack([self._members[s] for s in self._order])
            cfg = self._members[self._order[0]].config
            td = self._stack.update([self._pending[s] for s in self._order], cfg)
            self._results = {s: td[i] for i, s in enumerate(self._order)}
            self.updates += 1
        except BaseException as e:  # every waiting member must hear of it
            self._error = e
        finally:
            self._pending.clear()
            self._generation += 1
            self._cv.notify_all()


class StackedDDPG(DDPG):
    """A :class:`DDPG` whose updates are made jointly with the other members of ``group``.

    Built exactly as the plain agent (same seeded initial weights, replay, noise); only
    :meth:`_learn` differs. Its optimisers are unused: the group's stacked Adam holds the
    state, so :meth:`state_dict` is not available while it is a member.
    """

    def __init__(self, *args: Any, group: StackGroup, slot: int, **kwargs: Any):
        super().__init__(*args, **kwargs)
        self.group, self.slot = group, int(slot)
        group.join(self, self.slot)

    def _learn(self, b: Any) -> torch.Tensor:
        return self.group.submit(self.slot, b)

    def leave(self) -> None:
        """Leave the group (idempotent). The agent keeps its weights, not its Adam state, so
        it can act and be evaluated afterwards but not train."""
        self.group.leave(self.slot)

    def state_dict(self) -> dict[str, Any]:
        raise NotImplementedError("a stacked agent's optimiser state lives in its StackGroup")
