"""Shared machinery for environments whose physics can change between episodes.

Every rgsc environment takes its physics as constructor keywords, exposes them as
``env.unwrapped.physics`` (a dict) and accepts ``env.unwrapped.set_physics(**params)``.
A change is *staged* and takes effect at the next ``reset()``: a curriculum can switch
settings between episodes without rebuilding the env, and an episode in flight never sees
its dynamics change under it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from rgsc.checks import check_positive


def check_action(action: Any, shape: tuple[int, ...]) -> np.ndarray:
    """Return ``action`` as a float array of ``shape``; raise ``ValueError`` naming it otherwise."""
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(
            f"action must be a numeric array of shape {shape}, got {action!r}"
        ) from None
    if a.shape != shape:
        # A scalar for a 1-d action is a common and harmless convenience.
        if a.size == int(np.prod(shape)) and a.ndim <= 1:
            a = a.reshape(shape)
        else:
            raise ValueError(f"action must have shape {shape}, got shape {a.shape}: {action!r}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action must be finite, got {action!r}")
    return a


class PhysicsMixin:
    """Validated, staged physics parameters for a Gymnasium env.

    Subclasses set ``PHYSICS_DEFAULTS`` (name -> default value) and implement
    ``_apply_physics(self, params)``, which recomputes derived quantities. ``__init__`` of
    the subclass calls ``self._init_physics(**kwargs)`` once.
    """

    PHYSICS_DEFAULTS: Mapping[str, float] = {}

    def _validate_physics(self, params: Mapping[str, Any]) -> dict[str, float]:
        out = {}
        for name, value in params.items():
            if name not in self.PHYSICS_DEFAULTS:
                known = ", ".join(sorted(self.PHYSICS_DEFAULTS))
                raise ValueError(
                    f"unknown physics parameter {name!r} for {type(self).__name__} (known: {known})"
                )
            out[name] = check_positive(name, value)
        return out

    def _init_physics(self, **params: Any) -> None:
        values = dict(self.PHYSICS_DEFAULTS)
        values.update(self._validate_physics(params))
        self._physics = values
        self._pending_physics: dict[str, float] | None = None
        self._apply_physics(dict(values))

    @property
    def physics(self) -> dict[str, float]:
        """The physics in force for the current episode (a copy)."""
        return dict(self._physics)

    def set_physics(self, **params: Any) -> None:
        """Stage new physics values; they take effect at the next ``reset()``.

        Raises ``ValueError`` naming the value if a name is unknown or a value is not a
        finite positive number. On error nothing is staged.
        """
        validated = self._validate_physics(params)
        staged = dict(self._pending_physics or self._physics)
        staged.update(validated)
        self._pending_physics = staged

    def _commit_physics(self) -> None:
        """Called at the start of ``reset()``: bring staged physics into force."""
        if self._pending_physics is not None:
            self._physics = self._pending_physics
            self._pending_physics = None
            self._apply_physics(dict(self._physics))

    def _apply_physics(self, params: dict[str, float]) -> None:  # pragma: no cover - abstract
        raise NotImplementedError
