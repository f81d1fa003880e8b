"""The hand-written DDPG update made from C++: the same ATen calls without Python per op.

Why: after :mod:`rgsc.agents.manual_grad` an update is about a hundred tensor ops, and at
batch 64 each op's Python call (argument parsing, wrapping the result) is a measurable
share of it. ``native_update.cpp`` makes exactly those calls — the same kernels on the same
operands in the same order, ``c10::InferenceMode`` as ``torch.inference_mode`` — from one
C++ function, so the results are **bit-identical** to the Python path (tested over whole
training runs, uniform and prioritized). Measured 1.16× per update here (paired blocks in
one process; ``docs/decisions.md``, "Performance").

**Build.** Compiled on first use with ``torch.utils.cpp_extension`` (a C++ compiler and
``ninja``; about 25 s here) into :func:`rgsc.paths.extensions_dir`, under a name that
hashes the source, torch's version and the Python ABI, so a change to any of them builds
anew. Concurrent processes (a sweep's workers) take an ``flock`` in turn: one builds, the
others then load its library. A finished library is loaded directly, without
``cpp_extension`` (whose import pulls in setuptools). ``make install`` builds it once.

**Switch.** ``RGSC_NATIVE``: ``auto`` (default: use it if it builds, else warn once and
use the Python path), ``0`` (never), ``1`` (require it: an error if it cannot be built).
It is an environment variable rather than a :class:`~rgsc.agents.ddpg.DDPGConfig` field
because it changes no number, so it must not change a run's content hash. CPU only: on
CUDA the Python path runs (the C++ calls would dispatch there too, but it is not tested).
"""

from __future__ import annotations

import contextlib
import fcntl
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
from typing import TYPE_CHECKING, Any

import torch

from rgsc.paths import extensions_dir

if TYPE_CHECKING:  # pragma: no cover
    from rgsc.agents.ddpg import DDPG

SOURCE = Path(__file__).with_name("native_update.cpp")
CFLAGS = ("-O2",)
MODES = ("auto", "0", "1")


def mode() -> str:
    """``RGSC_NATIVE``'s value (``auto`` when unset); an unknown value is an error."""
    value = os.environ.get("RGSC_NATIVE", "auto").strip().lower() or "auto"
    if value not in MODES:
        raise ValueError(f"RGSC_NATIVE must be one of {', '.join(MODES)}; got {value!r}")
    return value


def module_name() -> str:
    """The library's name: a hash of what its binary depends on."""
    h = hashlib.sha256(SOURCE.read_bytes())
    for part in (torch.__version__, sys.version, sysconfig.get_platform(), *CFLAGS):
        h.update(b"\0" + part.encode())
    return f"rgsc_native_{h.hexdigest()[:12]}"


@contextlib.contextmanager
def _locked(path: Path):
    """An exclusive ``flock`` on ``path`` (released by the kernel if the process dies)."""
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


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
    with _locked(root / f"{name}.lock"):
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
            f"rgsc: the C++ update could not be built ({first}); using the Python path "
            "(same results, ~1.15x slower updates). Set RGSC_NATIVE=0 to silence this.",
            RuntimeWarning,
            stacklevel=2,
        )
        return None


def _flat_actor(net: Any) -> list[torch.Tensor]:
    out = [t for wb in net.hidden for t in wb]
    return [*out, *net.out, net.offset, net.scale]


def _flat_critic(net: Any) -> list[torch.Tensor]:
    out = [*net.obs, *net.joint_h, net.joint_a]
    return [*out, *(t for wb in net.hidden for t in wb), *net.out]


class NativeLearner:
    """One agent's update in C++, holding its tensors (built at the agent's first update).

    Valid while the agent's optimisers keep the state it was built on (a loaded state
    replaces it: :meth:`valid` is then false and the agent builds a new one).
    """

    def __init__(self, agent: DDPG, seeds: Any):
        ext = extension()
        if ext is None:  # pragma: no cover - callers check available() first
            raise RuntimeError("the C++ update is not available")
        net, ao, co, c = agent._layers, agent.actor_opt, agent.critic_opt, agent.config
        self._key = (ao._state, ao._shared, co._state, co._shared)
        self.n = seeds.n
        self._impl = ext.Learner(
            _flat_actor(net.actor),
            _flat_critic(net.critic),
            _flat_actor(net.actor_target),
            _flat_critic(net.critic_target),
            agent._online,
            agent._target,
            ao.params, *ao._state, ao._shared, ao.lr, ao.weight_decay,
            co.params, *co._state, co._shared, co.lr, co.weight_decay,
            seeds.mean, seeds.neg_mean, float(c.gamma), float(c.tau),
        )  # fmt: skip
        self._weights = bool(c.prioritized)

    @staticmethod
    def usable(agent: DDPG) -> bool:
        """Can this agent's update run in C++ now? (CPU, fused Adam with one step count.)"""
        ao, co = agent.actor_opt, agent.critic_opt
        return (
            agent.device.type == "cpu"
            and ao._shared is not None
            and co._shared is not None
            and extension() is not None
        )

    def valid(self, agent: DDPG, n: int) -> bool:
        ao, co = agent.actor_opt, agent.critic_opt
        now = (ao._state, ao._shared, co._state, co._shared)
        return n == self.n and all(a is b for a, b in zip(self._key, now, strict=True))

    def act(self, obs: torch.Tensor) -> torch.Tensor:
        """The actor's output for ``obs`` (:func:`rgsc.agents.manual_grad.actor_forward`)."""
        return self._impl.act(obs)

    def learn(self, b: Any) -> torch.Tensor:
        """:func:`rgsc.agents.manual_grad.learn` on batch ``b``; returns its TD errors."""
        w = b.weights if self._weights else None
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
        print(f"rgsc: C++ update not built ({e}); training will use the Python path")
        return 1 if mode() == "1" else 0
    took = time.perf_counter() - t0
    print(f"rgsc: C++ update ready: {mod.__name__} in {extensions_dir()} ({took:.1f} s)")
    return 0
