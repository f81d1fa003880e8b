"""Gymnasium's Pendulum-v1 swing-up task with the bob's mass as a physics parameter.

:class:`PendulumEnv` is registered as ``rgsc/Pendulum-v0`` (300-step episodes);
:class:`PendulumBatch` steps many members, each with its own mass, in one numpy update.
Both share :func:`pendulum_step`, so a batch member follows the single env exactly.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import logger, spaces
from gymnasium.envs.classic_control import utils

from rgsc.checks import check_positive
from rgsc.envs.base import PhysicsMixin, check_action
from rgsc.envs.batch import NativeBatch

ENV_ID = "rgsc/Pendulum-v0"

GRAVITY = 10.0
LENGTH = 1.0
MAX_TORQUE = 2.0
MAX_SPEED = 8.0
DT = 0.05
#: Reset bounds on (θ, θ̇): θ ~ U[-π, π], θ̇ ~ U[-1, 1], as in Pendulum-v1.
RESET_HIGH = (math.pi, 1.0)


def angle_normalize(x: Any) -> Any:
    """Wrap an angle (scalar or array) into ``[-π, π)``."""
    return ((x + np.pi) % (2 * np.pi)) - np.pi


def pendulum_step(th: Any, thdot: Any, u: Any, mass: Any) -> tuple[Any, Any, Any]:
    """One Pendulum-v1 Euler step; works elementwise on scalars or arrays.

    ``u`` is the torque as float32 (the action space's dtype), already clipped to
    ``[-MAX_TORQUE, MAX_TORQUE]``; ``th``, ``thdot`` and ``mass`` are float64. Returns
    ``(new_th, new_thdot, reward)``, the reward computed from the state *before* the step.

    The torque terms are evaluated in float32, as Gymnasium's Pendulum-v1 evaluates them for a
    float32 action (NumPy 2 promotion); this keeps trajectories bit-identical to Gymnasium's,
    where a rounding difference of 1e-8 would otherwise grow to 1e-2 over an episode.
    """
    u = np.asarray(u, dtype=np.float32)[()]  # a scalar stays a NumPy scalar, as in Gymnasium
    coef = torque_coef(mass)
    cost = angle_normalize(th) ** 2 + 0.1 * thdot**2 + np.float32(0.001) * (u**2)
    new_th, new_thdot = pendulum_dynamics(th, thdot, u, coef)
    return new_th, new_thdot, -cost


def torque_coef(mass: Any) -> Any:
    """``3 / (m l²)``, the torque's gain in θ̈, in float32 as :func:`pendulum_step` uses it."""
    return np.asarray(3.0 / (mass * LENGTH**2), dtype=np.float32)


def pendulum_dynamics(th: Any, thdot: Any, u: Any, coef: Any) -> tuple[Any, Any]:
    """The state update of :func:`pendulum_step`, without the reward: ``(new_th, new_thdot)``.

    ``θ̇' = clip(θ̇ + dt (a sin θ + coef · u), ±MAX_SPEED)``, then ``θ' = θ + dt θ̇'``, with
    ``a = 3g/(2l)``. The env passes its float32 torque and :func:`torque_coef`; a model that
    works in float64 (the reference controller's) passes float64 ones. Elementwise.
    """
    accel = 3 * GRAVITY / (2 * LENGTH) * np.sin(th) + coef * u
    new_thdot = np.clip(thdot + accel * DT, -MAX_SPEED, MAX_SPEED)
    return th + new_thdot * DT, new_thdot


def _validate_batch_physics(
    cls: type, physics: Sequence[Mapping[str, Any]]
) -> dict[str, np.ndarray]:
    """Check a batch's physics settings against ``cls.PHYSICS_DEFAULTS``; return arrays by name."""
    if len(physics) == 0:
        raise ValueError(f"{cls.__name__} needs at least one physics setting")
    defaults = cls.PHYSICS_DEFAULTS
    columns: dict[str, list[float]] = {name: [] for name in defaults}
    for p in physics:
        for name in p:
            if name not in defaults:
                known = ", ".join(sorted(defaults))
                raise ValueError(
                    f"unknown physics parameter {name!r} for {cls.__name__} (known: {known})"
                )
        for name, default in defaults.items():
            columns[name].append(check_positive(name, p.get(name, default)))
    return {name: np.asarray(values, dtype=np.float64) for name, values in columns.items()}


def _check_render_mode(cls: type, render_mode: str | None) -> None:
    if render_mode is not None and render_mode not in cls.metadata["render_modes"]:
        modes = ", ".join(cls.metadata["render_modes"])
        raise ValueError(f"render_mode must be None or one of: {modes}; got {render_mode!r}")


class PendulumEnv(PhysicsMixin, gym.Env):
    """
    ## Description

    The inverted-pendulum swing-up problem of Gymnasium's `Pendulum-v1`, with the mass of the
    pendulum as a parameter. A rod of length 1 m hangs from a fixed pivot; a torque applied at
    the pivot must swing it up and balance it upright. The dynamics are Pendulum-v1's, step for
    step:

    *θ̈ = 3g/(2l) sin θ + 3u/(m l²)*, integrated with an Euler step of dt = 0.05 s,
    θ̇ clipped to [-8, 8] before θ is updated (g = 10, l = 1).

    Mass enters only the torque term and the torque limit stays 2 N m whatever the mass, so a
    heavier pendulum is a weaker motor: mass 10 is the same task as mass 1 with torque limit 0.2.
    θ = 0 is upright and θ grows counter-clockwise.

    ## Action Space

    A `ndarray` of shape `(1,)`, the torque at the pivot, rounded to float32 (the space's
    dtype) and clipped to the bounds, so trajectories equal Pendulum-v1's for float32 actions.

    | Num | Action | Min  | Max |
    |-----|--------|------|-----|
    | 0   | Torque | -2.0 | 2.0 |

    ## Observation Space

    A `ndarray` of shape `(3,)`, float32:

    | Num | Observation      | Min  | Max |
    |-----|------------------|------|-----|
    | 0   | x = cos(θ)       | -1.0 | 1.0 |
    | 1   | y = sin(θ)       | -1.0 | 1.0 |
    | 2   | Angular velocity | -8.0 | 8.0 |

    The true state `[θ, θ̇]` (float64) is `env.unwrapped.state`.

    ## Rewards

    *r = -(θ_n² + 0.1 θ̇² + 0.001 u²)*, with θ_n the angle normalised into [-π, π] and all
    terms taken before the step; from -16.27 (hanging down at full speed) to 0 (upright, at
    rest, no torque).

    ## Starting State

    θ ~ U[-π, π] and θ̇ ~ U[-1, 1], drawn from `self.np_random`. `reset(options=...)`
    accepts Pendulum-v1's `x_init` and `y_init` to change those bounds.

    ## Episode End

    The episode never terminates. It is truncated after 300 steps by the `TimeLimit` wrapper
    that `gymnasium.make("rgsc/Pendulum-v0")` adds.

    ## Arguments

    ```python
    >>> import gymnasium as gym
    >>> import rgsc
    >>> env = gym.make("rgsc/Pendulum-v0", mass=4.5, render_mode="rgb_array")
    >>> env.unwrapped.physics
    {'mass': 4.5}

    ```

    - `mass` (default 1.0): the pendulum's mass in kg, finite and > 0.
    - `render_mode`: `None` or `"rgb_array"`.

    Physics can be changed between episodes with `env.unwrapped.set_physics(mass=...)`; the
    change is staged and takes effect at the next `reset()`, never mid-episode. Invalid or
    unknown values raise `ValueError` naming them.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    PHYSICS_DEFAULTS = {"mass": 1.0}

    def __init__(self, render_mode: str | None = None, mass: float = 1.0, **physics: Any):
        _check_render_mode(type(self), render_mode)
        self.render_mode = render_mode
        self.max_speed = MAX_SPEED
        self.max_torque = MAX_TORQUE
        self.dt = DT
        self.g = GRAVITY
        self.l = LENGTH
        high = np.array([1.0, 1.0, MAX_SPEED], dtype=np.float32)
        self.action_space = spaces.Box(-MAX_TORQUE, MAX_TORQUE, shape=(1,), dtype=np.float32)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        self.state: np.ndarray | None = None
        self.last_u: float | None = None
        self.screen_dim = 500
        self._init_physics(mass=mass, **physics)

    def _apply_physics(self, params: dict[str, float]) -> None:
        self.m = params["mass"]

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._commit_physics()
        high = np.array(RESET_HIGH)
        if options:
            high = np.array(
                [
                    utils.verify_number_and_cast(options.get("x_init", RESET_HIGH[0])),
                    utils.verify_number_and_cast(options.get("y_init", RESET_HIGH[1])),
                ]
            )
        self.state = self.np_random.uniform(low=-high, high=high)
        self.last_u = None
        return self._get_obs(), {}

    def step(self, action: Any):
        if self.state is None:
            raise RuntimeError("call reset() before step()")
        a = check_action(action, self.action_space.shape)
        u = np.clip(np.float32(a[0]), -MAX_TORQUE, MAX_TORQUE)
        th, thdot = self.state
        new_th, new_thdot, reward = pendulum_step(th, thdot, u, self.m)
        self.state = np.array([new_th, new_thdot])
        self.last_u = float(u)
        # Truncation is the TimeLimit wrapper's job.
        return self._get_obs(), float(reward), False, False, {}

    def _get_obs(self) -> np.ndarray:
        th, thdot = self.state
        return np.array([np.cos(th), np.sin(th), thdot], dtype=np.float32)

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            logger.warn(
                "render() called without a render mode; "
                f'create the env with gym.make("{ENV_ID}", render_mode="rgb_array")'
            )
            return None
        th = 0.0 if self.state is None else float(self.state[0])
        return render_pendulum(th, self.m, self.last_u, self.screen_dim)

    def close(self) -> None:
        pass


def render_pendulum(th: float, mass: float, torque: float | None, size: int = 500) -> np.ndarray:
    """Draw a pendulum at angle ``th`` (0 upright) as a ``(size, size, 3)`` uint8 image.

    The bob's area grows with ``mass`` (radius ∝ ∛mass, a bob of constant density) and the
    rod's thickness with it; a red arc around the pivot shows the torque, its sweep
    proportional to ``|torque|`` and its head pointing the way the torque turns.
    """
    from PIL import Image, ImageDraw

    ss = 2  # supersampling factor, for smooth edges
    dim = size * ss
    img = Image.new("RGB", (dim, dim), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    scale = dim / (2.2 * 2)  # pixels per metre, as in Gymnasium's renderer
    c = dim / 2
    grow = float(np.clip(mass, 0.05, 30.0)) ** (1.0 / 3.0)
    rod_w = 0.06 * scale * grow
    bob_r = 0.1 * scale * grow
    tip = (c - LENGTH * scale * math.sin(th), c - LENGTH * scale * math.cos(th))

    # Faint circle the bob travels on, and a mark at upright (the goal).
    r_path = LENGTH * scale
    draw.ellipse(
        [c - r_path, c - r_path, c + r_path, c + r_path], outline=(225, 225, 225), width=ss
    )
    draw.line(
        [c, c - r_path - 0.12 * scale, c, c - r_path + 0.12 * scale],
        fill=(150, 200, 150),
        width=2 * ss,
    )

    # Rod (a rotated rectangle) and bob.
    ux, uy = (tip[0] - c) / r_path, (tip[1] - c) / r_path
    px, py = -uy * rod_w / 2, ux * rod_w / 2
    rod = [
        (c + px, c + py),
        (tip[0] + px, tip[1] + py),
        (tip[0] - px, tip[1] - py),
        (c - px, c - py),
    ]
    draw.polygon(rod, fill=(204, 77, 77))
    draw.ellipse(
        [tip[0] - bob_r, tip[1] - bob_r, tip[0] + bob_r, tip[1] + bob_r], fill=(170, 50, 50)
    )

    # Torque arrow: an arc around the pivot, counter-clockwise for positive torque.
    if torque is not None and abs(torque) > 1e-3:
        frac = min(abs(torque) / MAX_TORQUE, 1.0)
        r_arc = 0.3 * scale
        sweep = 270.0 * frac
        # PIL angles are in degrees clockwise from +x (image y points down).
        start = -90.0 + 45.0
        end = start + sweep
        box = [c - r_arc, c - r_arc, c + r_arc, c + r_arc]
        draw.arc(box, start, end, fill=(60, 60, 200), width=4 * ss)
        # Positive torque turns counter-clockwise on screen, i.e. towards decreasing PIL angle.
        head_deg, direction = (start, -1.0) if torque > 0 else (end, 1.0)
        a = math.radians(head_deg)
        hx, hy = c + r_arc * math.cos(a), c + r_arc * math.sin(a)
        # Tangent in the direction of travel (PIL angle increases clockwise on screen).
        tx, ty = -math.sin(a) * direction, math.cos(a) * direction
        nx, ny = -ty, tx
        head = 0.09 * scale
        draw.polygon(
            [
                (hx + tx * head, hy + ty * head),
                (hx + nx * head * 0.6, hy + ny * head * 0.6),
                (hx - nx * head * 0.6, hy - ny * head * 0.6),
            ],
            fill=(60, 60, 200),
        )

    # Pivot.
    pr = 0.05 * scale
    draw.ellipse([c - pr, c - pr, c + pr, c + pr], fill=(0, 0, 0))
    draw.text((12 * ss, 12 * ss), f"mass {mass:g} kg", fill=(0, 0, 0), font_size=14 * ss)
    img = img.resize((size, size), Image.Resampling.LANCZOS)
    return np.asarray(img, dtype=np.uint8).copy()


class PendulumBatch(NativeBatch):
    """``n`` pendulums, member ``i`` with ``physics[i]`` (a mapping with optional ``mass``).

    Follows the contract of :mod:`rgsc.envs.batch`: member ``i`` starts where
    ``PendulumEnv(**physics[i]).reset(seed=seeds[i])`` starts and follows its trajectory.
    The state is ``(n, 2)`` float64 ``[θ, θ̇]``, readable as :attr:`state`.
    """

    env_id = ENV_ID
    obs_dim, act_dim, state_dim = 3, 1, 2
    action_low = np.full(1, -MAX_TORQUE, dtype=np.float32)
    action_high = np.full(1, MAX_TORQUE, dtype=np.float32)

    def __init__(self, physics: Sequence[Mapping[str, Any]]):
        params = _validate_batch_physics(PendulumEnv, physics)
        self.mass = params["mass"]
        super().__init__(len(self.mass))

    def _initial_state(self, rng: np.random.Generator) -> np.ndarray:
        high = np.array(RESET_HIGH)
        return rng.uniform(low=-high, high=high)

    def _advance(self, actions: np.ndarray, alive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        u = np.clip(actions[:, 0].astype(np.float32), -MAX_TORQUE, MAX_TORQUE)
        th, thdot = self._state[:, 0], self._state[:, 1]
        new_th, new_thdot, reward = pendulum_step(th, thdot, u, self.mass)
        # The pendulum never terminates: members only truncate, together, so every member
        # is alive until the batch ends and the masking can usually be skipped.
        if alive.all():
            self._state[:, 0] = new_th
            self._state[:, 1] = new_thdot
            return reward, np.zeros(self.num_envs, dtype=bool)
        self._state[:, 0] = np.where(alive, new_th, th)
        self._state[:, 1] = np.where(alive, new_thdot, thdot)
        return np.where(alive, reward, 0.0), np.zeros(self.num_envs, dtype=bool)

    def _obs(self) -> np.ndarray:
        th, thdot = self._state[:, 0], self._state[:, 1]
        obs = np.empty((self.num_envs, 3), dtype=np.float32)  # float64 -> float32 on assignment
        np.cos(th, out=obs[:, 0], casting="same_kind")
        np.sin(th, out=obs[:, 1], casting="same_kind")
        obs[:, 2] = thdot
        return obs
