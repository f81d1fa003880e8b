"""Adam for DDPG's small networks: ``torch.optim.Adam(fused=True)``'s arithmetic, kept lean.

:class:`FastAdam` keeps Adam's state itself and calls the fused kernel with the arguments
``torch.optim.Adam`` passes it, so its steps are bit-identical (tested against
``torch.optim.Adam``), without ``Optimizer.step``'s per-call bookkeeping and without
importing ``torch._dynamo``, which building a ``torch.optim.Adam`` does. It hands its state
to the C++ update (:mod:`rgsc.agents.native`) as an :class:`AdamState`.
"""

from __future__ import annotations

import functools
from typing import Any, NamedTuple

import torch


class AdamState(NamedTuple):
    """A :class:`FastAdam`'s tensors, for a caller that steps them itself (the C++ update).

    The caller must step them exactly as :meth:`FastAdam.step` does: ``step`` += 1, then the
    fused kernel on all parameters. The tensors are the optimiser's own, updated in place.
    """

    params: list[torch.Tensor]
    exp_avg: list[torch.Tensor]
    exp_avg_sq: list[torch.Tensor]
    step: torch.Tensor
    """The one step count all parameters share."""
    lr: float
    weight_decay: float


#: ``torch.optim.Adam``'s defaults, which every optimiser here uses.
ADAM_BETAS, ADAM_EPS = (0.9, 0.999), 1e-8


def fused_adam_kernel(params, grads, exp_avgs, exp_avg_sqs, steps, lr, weight_decay) -> None:
    """The fused Adam kernel, called as ``torch.optim.Adam(fused=True)`` calls it.

    ``steps`` must already be incremented (torch increments them just before this call); one
    tensor may stand for several parameters, since the kernel only reads it.
    """
    torch._fused_adam_(
        params,
        grads,
        exp_avgs,
        exp_avg_sqs,
        [],
        steps,
        amsgrad=False,
        lr=float(lr),
        beta1=ADAM_BETAS[0],
        beta2=ADAM_BETAS[1],
        weight_decay=float(weight_decay),
        eps=ADAM_EPS,
        maximize=False,
        grad_scale=None,
        found_inf=None,
    )


def _fused_adam_step(params, grads, exp_avgs, exp_avg_sqs, steps, lr, weight_decay) -> None:
    """One step of the fused Adam kernel, exactly as ``torch.optim.Adam(fused=True)`` takes it."""
    torch._foreach_add_(steps, 1)
    fused_adam_kernel(params, grads, exp_avgs, exp_avg_sqs, steps, lr, weight_decay)


@functools.cache
def _fused_adam_works(device_type: str) -> bool:
    """Does the fused Adam kernel run on this device type? (probed once per process)

    Probed by calling the kernel, not by building ``torch.optim.Adam``: that imports
    ``torch._dynamo``, a slow import every fresh process would pay.
    """
    try:
        p = torch.zeros(4, device=device_type)
        m, v = torch.zeros_like(p), torch.zeros_like(p)
        step = torch.zeros((), dtype=torch.float32, device=device_type)
        _fused_adam_step([p], [torch.ones_like(p)], [m], [v], [step], 1e-3, 0.0)
        return bool(torch.isfinite(p).all())
    except (RuntimeError, TypeError, ValueError, NotImplementedError):
        return False


def make_adam(params, lr: float, weight_decay: float, device: torch.device) -> torch.optim.Adam:
    """Fused Adam where the device supports it (much faster per step), else foreach Adam."""
    params = list(params)
    if _fused_adam_works(device.type):
        return torch.optim.Adam(params, lr=lr, weight_decay=weight_decay, fused=True)
    return torch.optim.Adam(params, lr=lr, weight_decay=weight_decay, foreach=True)


class FastAdam:
    """``torch.optim.Adam(fused=True)``'s arithmetic without ``torch.optim``'s costs.

    Keeps Adam's state itself (zeros, as torch initialises it) and calls the fused kernel
    with torch's arguments: bit-identical results. A real ``torch.optim.Adam`` is built only
    to save or load state (:meth:`state_dict` is torch's format), or where the fused kernel
    is unavailable (then every step is its foreach ``step``).

    One step counter serves all parameters while they all get gradients (they always do in
    DDPG's losses): torch keeps one per parameter, all with the same value, and the kernel
    only reads them, so one scalar ``add_`` per step does. A step where a parameter has no
    gradient skips it, as torch does, and from then on each parameter counts its own steps.
    """

    def __init__(self, params, lr: float, weight_decay: float, device: torch.device):
        self.params = list(params)
        self.lr, self.weight_decay, self.device = float(lr), float(weight_decay), device
        self._opt: torch.optim.Adam | None = None
        self._state: tuple[list[torch.Tensor], list[torch.Tensor]] | None = None
        self._shared: torch.Tensor | None = None
        self._steps: list[torch.Tensor] = []
        self.fused: AdamState | None = None
        """The state as one :class:`AdamState` while it is fused with one shared step count
        (else None); a new object whenever the state tensors are replaced (a load)."""
        if _fused_adam_works(device.type):
            self._state = (
                [torch.zeros_like(p, memory_format=torch.preserve_format) for p in self.params],
                [torch.zeros_like(p, memory_format=torch.preserve_format) for p in self.params],
            )
            zero = torch.zeros((), dtype=torch.float32, device=device)
            self._set_steps([zero] * len(self.params))
        else:
            self._opt = make_adam(self.params, lr, weight_decay, device)

    def _set_steps(self, steps: list[torch.Tensor]) -> None:
        """Per-parameter step tensors; one shared tensor if their counts are all equal."""
        if steps and all(torch.equal(s, steps[0]) for s in steps):
            self._shared = steps[0].detach().clone()
            self._steps = [self._shared] * len(steps)
        else:
            self._shared = None
            self._steps = [s.detach().clone() for s in steps]
        self._refresh_fused()

    def _refresh_fused(self) -> None:
        if self._state is None or self._shared is None:
            self.fused = None
            return
        m, v = self._state
        self.fused = AdamState(self.params, m, v, self._shared, self.lr, self.weight_decay)

    @property
    def opt(self) -> torch.optim.Adam:
        """A ``torch.optim.Adam`` holding this optimiser's state (built on first use)."""
        if self._opt is None:
            self._opt = torch.optim.Adam(
                self.params, lr=self.lr, weight_decay=self.weight_decay, fused=True
            )
        if self._state is not None:
            m, v = self._state
            for p, mp, vp, sp in zip(self.params, m, v, self._steps, strict=True):
                # Each its own copy of the count: torch increments each one it holds.
                self._opt.state[p] = {"step": sp.clone(), "exp_avg": mp, "exp_avg_sq": vp}
        return self._opt

    def zero_grad(self) -> None:
        """``zero_grad(set_to_none=True)`` without the optimiser's per-call overhead."""
        for p in self.params:
            p.grad = None

    def step(self, grads: list[torch.Tensor | None] | None = None) -> None:
        """One Adam step with each parameter's ``.grad``, or with ``grads`` (one per
        parameter, in order; ``.grad`` is then neither read nor set)."""
        if grads is not None and len(grads) != len(self.params):
            raise ValueError(f"got {len(grads)} gradients for {len(self.params)} parameters")
        if self._state is None:
            if grads is not None:
                for p, g in zip(self.params, grads, strict=True):
                    p.grad = g
            self.opt.step()
            return
        m, v = self._state
        if grads is None:
            grads = [p.grad for p in self.params]
        if self._shared is not None and all(g is not None for g in grads):
            self._shared.add_(1)
            fused_adam_kernel(self.params, grads, m, v, self._steps, self.lr, self.weight_decay)
            return
        if self._shared is not None:  # counts will diverge: one tensor per parameter
            self._steps = [self._shared.clone() for _ in self.params]
            self._shared = None
            self._refresh_fused()
        # As torch: a parameter without a gradient is skipped.
        keep = [i for i, g in enumerate(grads) if g is not None]
        if keep:
            _fused_adam_step(
                [self.params[i] for i in keep],
                [grads[i] for i in keep],
                [m[i] for i in keep],
                [v[i] for i in keep],
                [self._steps[i] for i in keep],
                self.lr,
                self.weight_decay,
            )

    def state_dict(self) -> dict[str, Any]:
        return self.opt.state_dict()

    def load_state_dict(self, state: dict[str, Any]) -> None:
        opt = self.opt
        opt.load_state_dict(state)
        group = opt.param_groups[0]
        self.lr, self.weight_decay = float(group["lr"]), float(group["weight_decay"])
        if self._state is not None:  # take over the loaded tensors
            st = [opt.state[p] for p in self.params]
            self._state = ([s["exp_avg"] for s in st], [s["exp_avg_sq"] for s in st])
            self._set_steps([s["step"] for s in st])
