"""Deterministic policies: the actor wrapped for use, saved, and loaded without the trainer.

A saved policy is a folder with two files:

* ``actor.pt``: the actor's ``state_dict`` (loaded with ``torch.load(weights_only=True)``);
* ``policy.json``: everything needed to rebuild the actor (``obs_dim``, ``act_dim``, action
  bounds, hidden sizes) plus provenance (env id, physics trained on, training config).

Each file is written atomically (temp file in the same folder, then ``os.replace``), and
``policy.json`` is written last, so a folder with a ``policy.json`` has a complete actor.
"""

from __future__ import annotations

import io
import json
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import torch

from rgsc.agents.networks import Actor
from rgsc.files import atomic_write_bytes, atomic_write_text

FORMAT = "rgsc-policy"
FORMAT_VERSION = 1
ACTOR_FILE = "actor.pt"
META_FILE = "policy.json"


class Policy:
    """A deterministic policy ``obs (n, obs_dim) -> actions (n, act_dim)`` (numpy float32).

    Wraps an :class:`Actor`; from :meth:`rgsc.agents.DDPG.policy` it shares the live
    agent's weights, from :func:`load_policy` it owns a loaded copy. A 1-d observation gives
    a 1-d action. Evaluation runs under ``torch.inference_mode``.
    """

    def __init__(self, actor: Actor, metadata: dict[str, Any] | None = None):
        self.actor = actor
        self.metadata = dict(metadata or {})

    @property
    def obs_dim(self) -> int:
        return self.actor.obs_dim

    @property
    def act_dim(self) -> int:
        return self.actor.act_dim

    @property
    def action_low(self) -> np.ndarray:
        a = self.actor
        return (a.action_offset - a.action_scale).cpu().numpy()

    @property
    def action_high(self) -> np.ndarray:
        a = self.actor
        return (a.action_offset + a.action_scale).cpu().numpy()

    @property
    def device(self) -> torch.device:
        return self.actor.action_scale.device

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float32)
        single = x.ndim == 1
        if x.shape[-1] != self.obs_dim or x.ndim > 2:
            raise ValueError(f"obs must have shape (n, {self.obs_dim}), got shape {x.shape}")
        t = torch.from_numpy(np.ascontiguousarray(x.reshape(-1, self.obs_dim)))
        with torch.inference_mode():
            a = self.actor(t.to(self.device)).cpu().numpy()
        return a[0] if single else a

    def save(self, path: str | os.PathLike, **metadata: Any) -> Path:
        """Save this policy as a folder (see :func:`save_policy`)."""
        meta = {**self.metadata, **metadata}
        return save_policy(path, self.actor, metadata=meta)


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, np.generic):
        return x.item()
    return x


def save_policy(
    path: str | os.PathLike, actor: Actor, *, metadata: dict[str, Any] | None = None
) -> Path:
    """Write ``actor`` to the folder ``path`` (created if needed); returns the folder.

    ``metadata`` (JSON-serialisable: env id, physics, config, ...) is stored in
    ``policy.json`` next to the network description.
    """
    folder = Path(path)
    folder.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu() for k, v in actor.state_dict().items()}
    buffer = io.BytesIO()
    torch.save(state, buffer)
    atomic_write_bytes(folder / ACTOR_FILE, buffer.getvalue())
    meta = {
        **_jsonable(metadata or {}),
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "obs_dim": actor.obs_dim,
        "act_dim": actor.act_dim,
        "action_low": _jsonable((actor.action_offset - actor.action_scale).cpu().numpy()),
        "action_high": _jsonable((actor.action_offset + actor.action_scale).cpu().numpy()),
        "hidden_sizes": list(actor.hidden_sizes),
    }
    text = json.dumps(meta, indent=2, sort_keys=True, allow_nan=False) + "\n"
    atomic_write_text(folder / META_FILE, text)
    return folder


@contextmanager
def torch_threads(n: int = 1) -> Iterator[None]:
    """Run the block with ``torch.set_num_threads(n)``, then restore the previous count.

    Evaluating these small actors on batches of tens to thousands of rows is fastest on one
    thread; on a busy machine a second thread can make each forward pass many times slower
    (its workers spin while they wait for a core)."""
    before = torch.get_num_threads()
    torch.set_num_threads(int(n))
    try:
        yield
    finally:
        torch.set_num_threads(before)


def has_policy(path: str | os.PathLike) -> bool:
    """Whether ``path`` is a policy folder or a run folder holding one as ``policy/`` (what
    :func:`load_policy` reads). Runs trained without ``--save-weights`` have none."""
    folder = Path(path)
    return (folder / META_FILE).is_file() or (folder / "policy" / META_FILE).is_file()


def load_policy(path: str | os.PathLike, device: str | torch.device = "cpu") -> Policy:
    """Load a policy folder written by :func:`save_policy` (needs only the actor network).

    ``path`` may also be a run folder that holds one as ``policy/``: a sweep record
    (``data/runs/paper/<hash>``) or an ``rgsc train --out`` folder.
    """
    folder = Path(path)
    if not (folder / META_FILE).is_file() and (folder / "policy" / META_FILE).is_file():
        folder = folder / "policy"
    meta_path = folder / META_FILE
    if not meta_path.is_file():
        raise FileNotFoundError(f"no {META_FILE} in {folder} (not a saved policy?)")
    meta = json.loads(meta_path.read_text())
    if meta.get("format") != FORMAT:
        raise ValueError(f"{meta_path} is not an {FORMAT} file (format={meta.get('format')!r})")
    actor = Actor(
        meta["obs_dim"],
        meta["act_dim"],
        meta["action_low"],
        meta["action_high"],
        meta["hidden_sizes"],
    )
    state = torch.load(folder / ACTOR_FILE, map_location="cpu", weights_only=True)
    actor.load_state_dict(state)
    actor.to(device).eval()
    for p in actor.parameters():
        p.requires_grad_(False)
    return Policy(actor, meta)
