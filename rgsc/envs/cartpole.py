"""Gymnasium's CartPole-v1 with a continuous force and the cart and pole masses as physics.

:class:`ContinuousCartPoleEnv` is registered as ``rgsc/CartPoleContinuous-v0`` (500-step
episodes); :class:`CartPoleBatch` steps many members, each with its own masses, in one numpy
update. Both share :func:`cartpole_step`, so a batch member follows the single env exactly.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import logger, spaces
from gymnasium.envs.classic_control import utils

from rgsc.envs.base import PhysicsMixin, check_action
from rgsc.envs.batch import NativeBatch
from rgsc.envs.pendulum import _check_render_mode, _validate_batch_physics

ENV_ID = "rgsc/CartPoleContinuous-v0"

GRAVITY = 9.8
LENGTH = 0.5  # half the pole's length, as in Gymnasium
FORCE_MAG = 10.0
TAU = 0.02
THETA_THRESHOLD = 12 * 2 * math.pi / 360
X_THRESHOLD = 2.4
RESET_BOUND = 0.05


def cartpole_step(
    state: tuple[Any, Any, Any, Any], force: Any, masscart: Any, masspole: Any
) -> tuple[tuple[Any, Any, Any, Any], Any]:
    """One CartPole-v1 Euler step; works elementwise on scalars or arrays.

    ``state`` is ``(x, x_dot, theta, theta_dot)``; ``force`` is in newtons. Returns
    ``(new_state, terminated)``. The arithmetic is Gymnasium's, term for term, so at
    ``force = ±10`` the result is bit-identical to CartPole-v1's actions 1 and 0.
    """
    x, x_dot, theta, theta_dot = state
    total_mass = masspole + masscart
    polemass_length = masspole * LENGTH
    costheta = np.cos(theta)
    sintheta = np.sin(theta)
    temp = (force + polemass_length * np.square(theta_dot) * sintheta) / total_mass
    thetaacc = (GRAVITY * sintheta - costheta * temp) / (
        LENGTH * (4.0 / 3.0 - masspole * np.square(costheta) / total_mass)
    )
    xacc = temp - polemass_length * thetaacc * costheta / total_mass
    x = x + TAU * x_dot
    x_dot = x_dot + TAU * xacc
    theta = theta + TAU * theta_dot
    theta_dot = theta_dot + TAU * thetaacc
    terminated = (
        (x < -X_THRESHOLD)
        | (x > X_THRESHOLD)
        | (theta < -THETA_THRESHOLD)
        | (theta > THETA_THRESHOLD)
    )
    return (x, x_dot, theta, theta_dot), terminated


class ContinuousCartPoleEnv(PhysicsMixin, gym.Env):
    """
    ## Description

    Gymnasium's `CartPole-v1` (Barto, Sutton and Anderson's cart-pole, Euler integration)
    with a continuous force and the masses of the cart and the pole as parameters. A pole is
    hinged to a cart on a frictionless track; the force pushing the cart must keep the pole
    upright. Gravity 9.8 m/s², pole half-length 0.5 m, time step 0.02 s; the total mass and the
    pole's mass × half-length are recomputed whenever a mass changes.

    ## Action Space

    A `ndarray` of shape `(1,)` in `[-1, 1]`: the action is clipped to `[-1, 1]` and
    multiplied by `force_mag = 10` N, positive pushing the cart right. Actions `+1` and `-1`
    give exactly CartPole-v1's discrete actions 1 and 0.

    | Num | Action              | Min  | Max |
    |-----|---------------------|------|-----|
    | 0   | Force / 10 N        | -1.0 | 1.0 |

    ## Observation Space

    A `ndarray` of shape `(4,)`, float32:

    | Num | Observation           | Min                 | Max               |
    |-----|-----------------------|---------------------|-------------------|
    | 0   | Cart position         | -4.8                | 4.8               |
    | 1   | Cart velocity         | -3.4e38             | 3.4e38            |
    | 2   | Pole angle            | ~ -0.418 rad (-24°) | ~ 0.418 rad (24°) |
    | 3   | Pole angular velocity | -3.4e38             | 3.4e38            |

    The velocities are unbounded; their bounds are float32's largest finite value rather
    than infinity. The float64 state is `env.unwrapped.state`.

    ## Rewards

    +1 for every step taken, including the terminating one (0 for steps taken after
    termination, which should not happen).

    ## Starting State

    All four state variables uniform in `(-0.05, 0.05)`, drawn from `self.np_random`;
    `reset(options={"low": ..., "high": ...})` changes the bounds as in CartPole-v1.

    ## Episode End

    1. Termination: the pole angle leaves ±12°.
    2. Termination: the cart position leaves ±2.4.
    3. Truncation: 500 steps, by the `TimeLimit` wrapper that
       `gymnasium.make("rgsc/CartPoleContinuous-v0")` adds.

    ## Arguments

    ```python
    >>> import gymnasium as gym
    >>> import rgsc
    >>> env = gym.make("rgsc/CartPoleContinuous-v0", cart_mass=3.0, pole_mass=0.5)
    >>> env.unwrapped.physics
    {'cart_mass': 3.0, 'pole_mass': 0.5}

    ```

    - `cart_mass` (default 1.0): mass of the cart in kg, finite and > 0.
    - `pole_mass` (default 0.1): mass of the pole in kg, finite and > 0.
    - `render_mode`: `None` or `"rgb_array"`.

    Physics can be changed between episodes with
    `env.unwrapped.set_physics(cart_mass=..., pole_mass=...)`; the change is staged and takes
    effect at the next `reset()`, never mid-episode. Invalid or unknown values raise
    `ValueError` naming them.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    PHYSICS_DEFAULTS = {"cart_mass": 1.0, "pole_mass": 0.1}

    def __init__(
        self,
        render_mode: str | None = None,
        cart_mass: float = 1.0,
        pole_mass: float = 0.1,
        **physics: Any,
    ):
        _check_render_mode(type(self), render_mode)
        self.render_mode = render_mode
        self.gravity = GRAVITY
        self.length = LENGTH
        self.force_mag = FORCE_MAG
        self.tau = TAU
        self.kinematics_integrator = "euler"
        self.theta_threshold_radians = THETA_THRESHOLD
        self.x_threshold = X_THRESHOLD
        big = np.finfo(np.float32).max
        high = np.array([X_THRESHOLD * 2, big, THETA_THRESHOLD * 2, big], dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        self.state: np.ndarray | None = None
        self.steps_beyond_terminated: int | None = None
        self.last_force: float | None = None
        self.screen_width = 600
        self.screen_height = 400
        self._init_physics(cart_mass=cart_mass, pole_mass=pole_mass, **physics)

    def _apply_physics(self, params: dict[str, float]) -> None:
        self.masscart = params["cart_mass"]
        self.masspole = params["pole_mass"]
        self.total_mass = self.masspole + self.masscart
        self.polemass_length = self.masspole * self.length

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._commit_physics()
        low, high = utils.maybe_parse_reset_bounds(options, -RESET_BOUND, RESET_BOUND)
        self.state = self.np_random.uniform(low=low, high=high, size=(4,))
        self.steps_beyond_terminated = None
        self.last_force = None
        return np.array(self.state, dtype=np.float32), {}

    def step(self, action: Any):
        if self.state is None:
            raise RuntimeError("call reset() before step()")
        a = check_action(action, self.action_space.shape)
        force = self.force_mag * float(np.clip(a[0], -1.0, 1.0))
        new_state, terminated = cartpole_step(
            tuple(self.state), force, self.masscart, self.masspole
        )
        self.state = np.array(new_state, dtype=np.float64)
        self.last_force = force
        terminated = bool(terminated)
        if not terminated:
            reward = 1.0
        elif self.steps_beyond_terminated is None:
            self.steps_beyond_terminated = 0
            reward = 1.0
        else:
            if self.steps_beyond_terminated == 0:
                logger.warn(
                    "step() called after the episode terminated; call reset() first. "
                    "Further steps are undefined behaviour and earn reward 0."
                )
            self.steps_beyond_terminated += 1
            reward = 0.0
        # Truncation is the TimeLimit wrapper's job.
        return np.array(self.state, dtype=np.float32), reward, terminated, False, {}

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            logger.warn(
                "render() called without a render mode; "
                f'create the env with gym.make("{ENV_ID}", render_mode="rgb_array")'
            )
            return None
        state = np.zeros(4) if self.state is None else self.state
        return render_cartpole(
            float(state[0]),
            float(state[2]),
            self.masscart,
            self.masspole,
            self.last_force,
            self.screen_width,
            self.screen_height,
        )

    def close(self) -> None:
        pass


def render_cartpole(
    x: float,
    theta: float,
    cart_mass: float,
    pole_mass: float,
    force: float | None = None,
    width: int = 600,
    height: int = 400,
) -> np.ndarray:
    """Draw the cart-pole as a ``(height, width, 3)`` uint8 image.

    The cart's size grows with ``cart_mass`` (area ∝ mass^(2/3), a body of constant
    density) and the pole's thickness with ``pole_mass`` (width ∝ √mass); red dashes mark the
    ±2.4 termination bounds and a blue arrow on the cart shows the force.
    """
    from PIL import Image, ImageDraw

    ss = 2  # supersampling factor, for smooth edges
    w, h = width * ss, height * ss
    img = Image.new("RGB", (w, h), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    scale = w / (X_THRESHOLD * 2)  # pixels per metre, as in Gymnasium's renderer
    track_y = h * 0.7

    def sx(pos: float) -> float:
        return pos * scale + w / 2.0

    # Track and termination bounds.
    draw.line([0, track_y, w, track_y], fill=(0, 0, 0), width=2 * ss)
    for bound in (-X_THRESHOLD, X_THRESHOLD):
        bx = sx(bound) - math.copysign(2 * ss, bound)
        for y0 in range(int(track_y - 60 * ss), int(track_y + 20 * ss), 10 * ss):
            draw.line([bx, y0, bx, y0 + 5 * ss], fill=(200, 60, 60), width=2 * ss)

    grow_cart = float(np.clip(cart_mass, 0.05, 30.0)) ** (1.0 / 3.0)
    cart_w, cart_h = 50.0 * ss * grow_cart, 30.0 * ss * grow_cart
    cx = sx(x)
    cart_top = track_y - cart_h * 0.6
    draw.rectangle(
        [cx - cart_w / 2, cart_top, cx + cart_w / 2, cart_top + cart_h], fill=(40, 40, 40)
    )
    wheel_r = 5.0 * ss * grow_cart
    for wx in (cx - cart_w / 3, cx + cart_w / 3):
        wy = cart_top + cart_h
        draw.ellipse([wx - wheel_r, wy - wheel_r, wx + wheel_r, wy + wheel_r], fill=(90, 90, 90))

    # Pole: full length 2 * LENGTH, hinged at the top of the cart; theta > 0 leans right.
    axle = (cx, cart_top + cart_h * 0.25)
    pole_len = 2 * LENGTH * scale
    # A rod of fixed length: mass ∝ cross-section, so width ∝ √mass (10 px at the default).
    pole_w = 10.0 * ss * math.sqrt(float(np.clip(pole_mass, 1e-3, 100.0)) / 0.1)
    pole_w = float(np.clip(pole_w, 2.0 * ss, 40.0 * ss))
    ux, uy = math.sin(theta), -math.cos(theta)
    px, py = -uy * pole_w / 2, ux * pole_w / 2
    tip = (axle[0] + ux * pole_len, axle[1] + uy * pole_len)
    draw.polygon(
        [
            (axle[0] + px, axle[1] + py),
            (tip[0] + px, tip[1] + py),
            (tip[0] - px, tip[1] - py),
            (axle[0] - px, axle[1] - py),
        ],
        fill=(202, 152, 101),
    )
    ar = min(max(pole_w / 2, 3.0 * ss), cart_h * 0.2)
    draw.ellipse([axle[0] - ar, axle[1] - ar, axle[0] + ar, axle[1] + ar], fill=(129, 132, 203))

    # Force arrow along the track, length proportional to |force|.
    if force is not None and abs(force) > 1e-3:
        direction = math.copysign(1.0, force)
        length = 60.0 * ss * min(abs(force) / FORCE_MAG, 1.0)
        y = cart_top + cart_h * 0.55
        x0 = cx + direction * cart_w / 2
        x1 = x0 + direction * length
        head = 8.0 * ss
        draw.line([x0, y, x1, y], fill=(60, 60, 200), width=3 * ss)
        draw.polygon(
            [(x1 + direction * head, y), (x1, y - head * 0.7), (x1, y + head * 0.7)],
            fill=(60, 60, 200),
        )

    draw.text(
        (12 * ss, 12 * ss),
        f"cart {cart_mass:g} kg, pole {pole_mass:g} kg",
        fill=(0, 0, 0),
        font_size=14 * ss,
    )
    img = img.resize((width, height), Image.Resampling.LANCZOS)
    return np.asarray(img, dtype=np.uint8).copy()


class CartPoleBatch(NativeBatch):
    """``n`` cart-poles, member ``i`` with ``physics[i]`` (optional ``cart_mass``, ``pole_mass``).

    Follows the contract of :mod:`rgsc.envs.batch`: member ``i`` starts where
    ``ContinuousCartPoleEnv(**physics[i]).reset(seed=seeds[i])`` starts and follows its
    trajectory; a member that terminates is frozen while the others go on. The state is
    ``(n, 4)`` float64 ``[x, x_dot, theta, theta_dot]``, readable as :attr:`state`.
    """

    env_id = ENV_ID
    obs_dim, act_dim, state_dim = 4, 1, 4
    action_low = np.full(1, -1.0, dtype=np.float32)
    action_high = np.full(1, 1.0, dtype=np.float32)

    def __init__(self, physics: Sequence[Mapping[str, Any]]):
        params = _validate_batch_physics(ContinuousCartPoleEnv, physics)
        self.cart_mass = params["cart_mass"]
        self.pole_mass = params["pole_mass"]
        super().__init__(len(self.cart_mass))

    def _initial_state(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(low=-RESET_BOUND, high=RESET_BOUND, size=(4,))

    def _advance(self, actions: np.ndarray, alive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        force = FORCE_MAG * np.clip(actions[:, 0], -1.0, 1.0)
        new_state, terminated = cartpole_step(
            tuple(self._state.T), force, self.cart_mass, self.pole_mass
        )
        self._state = np.where(alive[:, None], np.stack(new_state, axis=1), self._state)
        # +1 for every step taken, the terminating one included
        return alive.astype(np.float64), np.asarray(terminated, dtype=bool)

    def _obs(self) -> np.ndarray:
        return self._state.astype(np.float32)
