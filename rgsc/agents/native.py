"""DDPG's update with hand-written gradients, in C++: the autograd update's exact bits, faster.

``native_update.cpp`` computes :meth:`rgsc.agents.DDPG.reference_update` (the autograd
version, the readable definition) with its backward passes written out: each step calls the
kernel autograd's derivative formula calls, on operands of the same layout, in the same
order, under ``c10::InferenceMode``, so the results are **bit-identical** to autograd's
(``tests/test_ddpg.py`` checks whole training runs, uniform and prioritized, several batch
sizes, depths and action sizes). It skips autograd's graph and Python's cost per op.

**The interface.** The agent hands over its tensors once, as an :class:`UpdateTensors`
(networks, targets, both optimisers' :class:`~rgsc.agents.optim.AdamState`), and the
learner updates them in place; it reads nothing else of the agent.

**Build.** Compiled on first use with ``torch.utils.cpp_extension`` (a C++ compiler and
``ninja``) into :func:`rgsc.paths.extensions_dir`, under a name that hashes the source,
torch's version and the Python ABI, so a change to any of them builds anew. Concurrent
processes (a sweep's workers) take an ``flock`` in turn: one builds, the others then load
its library. A finished library is loaded directly, without ``cpp_extension`` (whose import
pulls in setuptools). ``make install`` builds it once.

**Switch.** ``RGSC_NATIVE``: ``auto`` (default: use it if it builds, else warn once and
use autograd), ``0`` (never), ``1`` (require it: an error if it cannot be built). It is an
environment variable rather than a config field because it changes no number. CPU only: on
CUDA autograd runs (the C++ calls would dispatch there too, but it is not tested).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.machinery
import importlib.util
import os
import shutil
import sys
import sysconfig
import tempfile
import warnings
from pathlib import Path
from types import ModuleType
from typing import NamedTuple

import torch

from rgsc.agents.networks import Actor, Critic
from rgsc.agents.optim import AdamState
from rgsc.agents.replay import Batch
from rgsc.checks import check_choice
from rgsc.files import locked
from rgsc.paths import extensions_dir

SOURCE = Path(__file__).with_name("native_update.cpp")
CFLAGS = ("-O2",)
MODES = ("auto", "0", "1")


def mode() -> str:
    """``RGSC_NATIVE``'s value (``auto`` when unset); an unknown value is an error."""
    value = os.environ.get("RGSC_NATIVE", "auto").strip().lower() or "auto"
    return check_choice("RGSC_NATIVE", value, MODES)


def module_name() -> str:
    """The library's name: a hash of what its binary depends on."""
    h = hashlib.sha256(SOURCE.read_bytes())
    for part in (torch.__version__, sys.version, sysconfig.get_platform(), *CFLAGS):
        h.update(b"\0" + part.encode())
    return f"rgsc_native_{h.hexdigest()[:12]}"


def _import(name: str, so: Path) -> ModuleType:
    loader = importlib.machinery.ExtensionFileLoader(name, str(so))
    spec = importlib.util.spec_from_file_location(name, so, loader=loader)
    if spec is None:  # pragma: no cover - only for a path importlib cannot read
        raise ImportError(f"cannot load {so}")
    mod = importlib.util.module_from_spec(spec)
    loader.exec_module(mod)
    return mod


def build(verbose: bool = False) -> ModuleType:
    """The compiled module: loaded if built before, else built now (then loaded)."""
    name = module_name()
    root = extensions_dir()
    root.mkdir(parents=True, exist_ok=True)
    so = root / f"{name}{importlib.machinery.EXTENSION_SUFFIXES[0]}"
    if name in sys.modules:  # loaded already (an extension module loads once per process)
        return sys.modules[name]
    if so.exists():
        return _import(name, so)
    with locked(root / f"{name}.lock"):
        if so.exists():  # another process built it while this one waited
            return _import(name, so)
        from torch.utils import cpp_extension

        # Built in a fresh folder, then renamed into place: a reader never sees a partial
        # library. ninja may come from this interpreter's environment (the `ninja` wheel).
        tmp = Path(tempfile.mkdtemp(prefix=f"{name}-", dir=root))
        path = os.environ.get("PATH", "")
        os.environ["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), path])
        try:
            mod = cpp_extension.load(
                name,
                [str(SOURCE)],
                extra_cflags=list(CFLAGS),
                build_directory=str(tmp),
                verbose=verbose,
            )
            built = Path(mod.__file__)
            os.replace(built, so)
        finally:
            os.environ["PATH"] = path
            shutil.rmtree(tmp, ignore_errors=True)
        return mod


@functools.cache
def extension() -> ModuleType | None:
    """The compiled module, or ``None`` where it is switched off or cannot be built."""
    m = mode()
    if m == "0":
        return None
    try:
        return build()
    except Exception as e:  # a missing compiler or ninja shows up as several error types
        # One line (a compiler's output can be pages; the chained exception keeps it).
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        if m == "1":
            raise RuntimeError(f"RGSC_NATIVE=1 but the C++ update cannot be built: {first}") from e
        warnings.warn(
            f"rgsc: the C++ update could not be built ({first}); using autograd "
            "(same results, slower updates). Set RGSC_NATIVE=0 to silence this.",
            RuntimeWarning,
            stacklevel=2,
        )
        return None


def actor_tensors(actor: Actor) -> list[torch.Tensor]:
    """``[w_1, b_1, …, w_out, b_out, offset, scale]``: the actor as the C++ reads it."""
    layers = [*actor.hidden, actor.out]
    return [t for m in layers for t in (m.weight, m.bias)] + [
        actor.action_offset,
        actor.action_scale,
    ]


def critic_tensors(critic: Critic) -> list[torch.Tensor]:
    """``[w_obs, b_obs, w_jh, b_jh, w_ja, w_2, b_2, …, w_out, b_out]``, as the C++ reads it."""
    head = [critic.fc_obs.weight, critic.fc_obs.bias, critic.joint_h.weight, critic.joint_h.bias]
    rest = [t for m in [*critic.hidden, critic.out] for t in (m.weight, m.bias)]
    return [*head, critic.joint_a.weight, *rest]


class UpdateTensors(NamedTuple):
    """Everything the C++ update reads and writes, all updated in place."""

    actor: list[torch.Tensor]
    """:func:`actor_tensors` of the online actor."""
    critic: list[torch.Tensor]
    """:func:`critic_tensors` of the online critic."""
    actor_target: list[torch.Tensor]
    critic_target: list[torch.Tensor]
    online: list[torch.Tensor]
    """The online parameters, actor's then critic's, in ``parameters()`` order."""
    target: list[torch.Tensor]
    """The target parameters in the same order: ``target ← target + τ (online − target)``."""
    actor_opt: AdamState
    critic_opt: AdamState
    gamma: float
    tau: float
    prioritized: bool
    """Weight the critic's squared TD errors by the batch's importance weights."""


class NativeLearner:
    """The C++ update over one agent's :class:`UpdateTensors`, for batches of ``batch_size``."""

    def __init__(self, tensors: UpdateTensors, batch_size: int):
        ext = extension()
        if ext is None:  # pragma: no cover - callers check extension() first
            raise RuntimeError("the C++ update is not available")
        t, ao, co = tensors, tensors.actor_opt, tensors.critic_opt
        self.tensors, self.batch_size = tensors, int(batch_size)
        # ∂ mean(·)/∂x as autograd seeds it (ones / n), and −1/n for the actor's −mean(Q).
        like = torch.zeros(self.batch_size, 1, device=ao.step.device)
        with torch.inference_mode():
            mean = torch.ones_like(like) / like.numel()
            neg_mean = torch.full_like(like, -1.0) / like.numel()
        self._impl = ext.Learner(
            t.actor, t.critic, t.actor_target, t.critic_target, t.online, t.target,
            ao.params, ao.exp_avg, ao.exp_avg_sq, ao.step, ao.lr, ao.weight_decay,
            co.params, co.exp_avg, co.exp_avg_sq, co.step, co.lr, co.weight_decay,
            mean, neg_mean, float(t.gamma), float(t.tau),
        )  # fmt: skip

    def act(self, obs: torch.Tensor) -> torch.Tensor:
        """The actor's output for ``obs`` (the same ops as :meth:`Actor.forward`)."""
        return self._impl.act(obs)

    def learn(self, b: Batch) -> torch.Tensor:
        """One update on batch ``b`` (``batch_size`` rows); returns its TD errors."""
        w = b.weights if self.tensors.prioritized else None
        return self._impl.learn(b.obs, b.actions, b.rewards, b.next_obs, b.dones, w)


def main(verbose: bool = False) -> int:
    """Build (or find) the library now and say so; ``make install`` calls this."""
    import time

    t0 = time.perf_counter()
    try:
        if mode() == "0":
            print("rgsc: RGSC_NATIVE=0: the C++ update is switched off")
            return 0
        mod = build(verbose=verbose)
    except Exception as e:
        print(f"rgsc: C++ update not built ({e}); training will use autograd")
        return 1 if mode() == "1" else 0
    took = time.perf_counter() - t0
    print(f"rgsc: C++ update ready: {mod.__name__} in {extensions_dir()} ({took:.1f} s)")
    return 0
