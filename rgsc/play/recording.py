"""One recorded episode of a policy, with the env's own frames and the quantity the protocol reads.

:func:`record` runs one deterministic episode of a policy (a saved actor from
:func:`rgsc.agents.load_policy`, or any ``obs -> action`` callable such as a reference
controller) from ``reset(seed)``, with the env's registered time limit lifted as
:mod:`rgsc.protocols` lifts it, and keeps the env's own frames (``render_mode="rgb_array"``)
together with the trajectory and, per state, the quantity the test protocol reads
(:func:`measure`): the deviation from upright for the pendulums, the pole's angle for
cart-pole, the ball–goal distance for ball-push; :func:`window_max` reads it over the
protocol's window.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from rgsc.envs import ENVS, physics_keys
from rgsc.evaluation import PENDULUM_ENVS, ball_distance, eval_seeds, pendulum_angle

Policy = Callable[[np.ndarray], np.ndarray]

#: Seconds of simulated time per env step: the default frame rate plays an episode in real time.
STEP_SECONDS = {
    "rgsc/Pendulum-v0": 0.05,
    "rgsc/PymunkPendulum-v0": 0.05,
    "rgsc/BallPush-v0": 0.05,
    "rgsc/CartPoleContinuous-v0": 0.02,
}
#: Frames are downscaled to this width (pixels) unless told otherwise: a 600-step pendulum
#: GIF stays about a megabyte.
DEFAULT_WIDTH = 320
_ENGINE = {env_id: engine for engine, env_id in PENDULUM_ENVS.items()}


def measure_of(env_id: str) -> tuple[str, str]:
    """(name, axis label) of the per-state quantity :func:`record` returns for ``env_id``."""
    if env_id in _ENGINE:
        return "deviation_deg", "deviation from upright (°)"
    if env_id == "rgsc/CartPoleContinuous-v0":
        return "pole_angle_deg", "pole angle from upright (°)"
    return "distance", "ball–goal distance"


def measure(env_id: str, obs: np.ndarray) -> np.ndarray:
    """The per-state quantity of :func:`measure_of` from observations ``(..., obs_dim)``."""
    if env_id in _ENGINE:
        return np.degrees(np.abs(pendulum_angle(obs, _ENGINE[env_id])))
    if env_id == "rgsc/CartPoleContinuous-v0":
        return np.degrees(np.abs(obs[..., 2]))
    return ball_distance(obs)


@dataclass
class Recording:
    """One recorded episode. States are indexed ``0..n``: 0 the start, ``t`` after step ``t``."""

    env_id: str
    physics: dict[str, float]
    seed: int
    steps: int
    """Steps asked for; the episode may end sooner when it terminates (cart-pole falls)."""
    obs: np.ndarray
    """``(n + 1, obs_dim)`` observations."""
    actions: np.ndarray
    """``(n, act_dim)`` the actions taken, clipped to the action space."""
    rewards: np.ndarray
    """``(n,)``."""
    terminated: bool
    frames: list[np.ndarray]
    """The kept frames, ``(H, W, 3)`` uint8, downscaled (empty when not rendered)."""
    frame_steps: np.ndarray
    """The state index of each kept frame: ``0, every, 2·every, …`` (and ``n`` when the
    episode terminated between two kept frames)."""
    every: int

    @property
    def n_steps(self) -> int:
        return len(self.rewards)

    @property
    def measure_name(self) -> str:
        return measure_of(self.env_id)[0]

    @property
    def values(self) -> np.ndarray:
        """``(n + 1,)`` the per-state quantity of :func:`measure_of`."""
        return measure(self.env_id, self.obs)

    @property
    def deviation_deg(self) -> np.ndarray | None:
        """``(n + 1,)`` |deviation from upright| in degrees per state (pendulums), else None."""
        return self.values if self.env_id in _ENGINE else None

    @property
    def fps(self) -> float:
        """Frames per second that play the episode in real time."""
        return 1.0 / (STEP_SECONDS[self.env_id] * self.every)

    @property
    def episode_return(self) -> float:
        return float(self.rewards.sum())


def check_physics(env_id: str, physics: Mapping[str, Any]) -> dict[str, float]:
    """``physics`` as floats; ``ValueError`` naming an unknown key or a non-positive value."""
    keys = physics_keys(env_id)
    out = {}
    for k, v in physics.items():
        if k not in keys:
            raise ValueError(f"unknown physics key {k!r} for {env_id} (known: {', '.join(keys)})")
        try:
            f = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"physics value {k}={v!r} is not a number") from None
        if not (f > 0 and np.isfinite(f)):
            raise ValueError(f"physics value {k}={v!r} must be a finite positive number")
        out[k] = f
    return out


@functools.lru_cache(maxsize=8)
def _font(size: int):
    from PIL import ImageFont

    return ImageFont.load_default(size=size)


def _label_frame(img, text: str):
    from PIL import ImageDraw

    draw = ImageDraw.Draw(img)
    font = _font(max(10, img.width // 26))
    box = draw.textbbox((0, 0), text, font=font)
    pad = 3
    draw.rectangle((0, img.height - box[3] - 2 * pad, box[2] + 2 * pad, img.height), fill="white")
    draw.text((pad, img.height - box[3] - pad), text, fill="black", font=font)
    return img


def _frame(env: Any, width: int, text: str | None) -> np.ndarray:  # (H, W, 3), downscaled, labelled
    from PIL import Image

    img = Image.fromarray(np.asarray(env.render(), dtype=np.uint8))
    if width and img.width > width:
        img = img.resize((width, round(img.height * width / img.width)), Image.Resampling.LANCZOS)
    if text:
        img = _label_frame(img, text)
    return np.asarray(img.convert("RGB"))


def record(
    policy: Policy,
    env_id: str,
    physics: Mapping[str, Any] | None = None,
    steps: int | None = None,
    seed: int | None = None,
    *,
    every: int = 1,
    width: int = DEFAULT_WIDTH,
    render: bool = True,
    label: bool = True,
) -> Recording:
    """Run ``policy`` for one episode of ``steps`` steps on ``env_id`` at ``physics``.

    ``steps`` defaults to the env's registered episode length and may be longer (the time
    limit is lifted); the episode stops early only when the env terminates. ``seed`` is the
    ``reset`` seed: by default the protocol's first test start (:func:`eval_seeds`). Every
    ``every``-th state's frame is kept (0, every, 2·every, …), downscaled to ``width`` pixels
    (0: full size) and, with ``label``, marked with the step and the protocol's quantity.
    The same arguments give the same frames and trajectory.
    """
    import gymnasium as gym

    import rgsc  # noqa: F401  (registers the envs)

    physics = check_physics(env_id, physics or {})
    steps = ENVS[env_id][1] if steps is None else int(steps)
    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps!r}")
    if int(every) < 1:
        raise ValueError(f"every must be >= 1, got {every!r}")
    every = int(every)
    seed = eval_seeds(1)[0] if seed is None else int(seed)
    env = gym.make(
        env_id, render_mode="rgb_array" if render else None, max_episode_steps=steps, **physics
    )
    if width and getattr(env.unwrapped, "screen_dim", 0) > width:
        env.unwrapped.screen_dim = width  # a renderer that can draw small: no downscaling
    name, _ = measure_of(env_id)
    unit = "°" if name.endswith("_deg") else ""
    what = {"deviation_deg": "from upright", "pole_angle_deg": "pole", "distance": "to goal"}[name]

    def text(t: int, o: np.ndarray) -> str | None:
        if not label:
            return None
        return f"step {t}/{steps}  {float(measure(env_id, o)):.1f}{unit} {what}"

    try:
        o, _ = env.reset(seed=seed)
        low, high = env.action_space.low, env.action_space.high
        obs, acts, rews = [np.asarray(o, dtype=np.float32)], [], []
        frames, frame_steps = [], []
        if render:
            frames.append(_frame(env, width, text(0, obs[0])))
            frame_steps.append(0)
        terminated = False
        for t in range(1, steps + 1):
            a = np.asarray(policy(obs[-1][None]), dtype=np.float32).reshape(low.shape)
            a = np.clip(a, low, high)
            o, r, terminated, truncated, _ = env.step(a)
            obs.append(np.asarray(o, dtype=np.float32))
            acts.append(a)
            rews.append(float(r))
            if render and (t % every == 0 or terminated):
                frames.append(_frame(env, width, text(t, obs[-1])))
                frame_steps.append(t)
            if terminated or truncated:
                break
    finally:
        env.close()
    act_dim = int(np.prod(env.action_space.shape))
    return Recording(
        env_id=env_id,
        physics=physics,
        seed=seed,
        steps=steps,
        obs=np.stack(obs),
        actions=np.asarray(acts, dtype=np.float32).reshape(-1, act_dim),
        rewards=np.asarray(rews, dtype=np.float64),
        terminated=bool(terminated),
        frames=frames,
        frame_steps=np.asarray(frame_steps, dtype=int),
        every=every,
    )


def window_max(values: np.ndarray, T: int, window: int | None = None) -> float:
    """The max of ``values`` (per state, 0 the start) over the protocol's window of an episode
    of ``T`` steps: its last :data:`rgsc.evaluation.WINDOW` states, ``T - window + 1 .. T``."""
    from rgsc.evaluation import WINDOW

    w = WINDOW if window is None else int(window)
    if not 1 <= w <= T < len(values):
        raise ValueError(f"need 1 <= window ({w}) <= T ({T}) < {len(values)} states")
    return float(np.max(values[T - w + 1 : T + 1]))
