"""A torque-controlled pendulum simulated by pymunk (Chipmunk2D), standing in for the paper's
Unity/PhysX pendulum: same task and scale as the gym Pendulum, a different physics engine."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pymunk
from gymnasium import spaces

from rgsc.envs.base import PhysicsMixin, check_action

_TWO_PI = 2.0 * math.pi


def wrap_angle(theta: float) -> float:
    """``theta`` wrapped to ``[-pi, pi)``."""
    w = (theta + math.pi) % _TWO_PI - math.pi
    return w - _TWO_PI if w >= math.pi else w


class PymunkPendulumEnv(PhysicsMixin, gym.Env):
    r"""
    ## Description

    The inverted-pendulum swing-up task of Gymnasium's ``Pendulum``, simulated by a second,
    independent physics engine, as the paper's custom Unity (PhysX) pendulum was. A uniform rod
    of length 1 and mass ``mass`` hangs from a ``pymunk.PivotJoint`` on a static body in a
    ``pymunk.Space`` with gravity ``g = 10`` (the gym pendulum's scale). The agent applies a
    torque to the rod; the goal is to swing it up and hold it upright above the pivot.

    pymunk integrates the motion: the rod is a dynamic body whose moment of inertia pymunk
    computes (``pymunk.moment_for_segment``, ``mass * l**2 / 12`` about its centre); the pivot
    constraint supplies the rest. The rigid-body equation is the gym pendulum's,
    ``theta'' = 3 g / (2 l) sin(theta) + 3 u / (m l**2)``, so at equal mass and torque the two
    envs pose the same task, but the integrator differs: gym takes one explicit Euler step of
    0.05 s, here each 0.05 s env step is split into 5 pymunk substeps of 0.01 s (Chipmunk's
    semi-implicit Euler plus an iterative constraint solver), about five times closer to the
    exact solution than gym's single step. Like the gym pendulum (and Unity's
    ``Rigidbody.maxAngularVelocity``), angular speed is limited to 8 rad/s; the limit is applied
    after every substep; where it binds, the rod's centre is put back on its circle about the
    pivot with the velocity of a rigid rotation, so the limit only takes energy out. As in gym
    the torque limit is 2 whatever the mass, so heavier rods are harder to swing up (at
    ``mass = 1`` it takes a few pumps).

    With no torque the rod never gains energy: its mechanical energy wobbles above its start by
    at most about 2 % of the rise from hanging to upright (the integrator's O(h) error), and the
    pivot holds the rod's centre within 0.013 of its distance 0.5, at the speed limit too.
    Chipmunk's velocity-level joint solve damps fast swings, though: a free swing through the
    bottom at 7.5 rad/s loses about 8 % of that rise per pass, one at 2 rad/s almost nothing.
    The gym pendulum does not damp.

    ## Action Space

    ``Box(-2.0, 2.0, (1,), float32)``: the torque applied to the rod (positive counter-clockwise,
    the direction of increasing ``theta``). Actions outside the bounds are clipped. An action of
    the wrong shape or with non-finite entries raises ``ValueError``.

    ## Observation Space

    ``Box([-pi, -8], [pi, 8], (2,), float32)``, as the paper's Unity env:

    | Num | Observation                                        | Min  | Max |
    |-----|----------------------------------------------------|------|-----|
    | 0   | ``theta``: angle from upright, wrapped to [-pi, pi) | -pi  | pi  |
    | 1   | ``theta_dot``: angular velocity (rad/s)             | -8.0 | 8.0 |

    ``theta = 0`` is upright, positive counter-clockwise. ``env.unwrapped.state`` holds the same
    two numbers in float64.

    ## Rewards

    The gym pendulum's: ``r = -(theta**2 + 0.1 * theta_dot**2 + 0.001 * u**2)`` with the state
    before the step (``theta`` wrapped) and the clipped torque ``u``. The maximum is 0 (upright,
    at rest, no torque); the minimum about -16.3.

    ## Starting State

    ``theta ~ U[-pi, pi]``, ``theta_dot ~ U[-1, 1]``, drawn from ``self.np_random``. ``reset``
    also accepts ``options={"state": (theta, theta_dot)}`` to start from a given state.

    ## Episode End

    No termination; the registered id ``rgsc/PymunkPendulum-v0`` truncates after 300 steps.

    ## Arguments

    ```python
    gymnasium.make("rgsc/PymunkPendulum-v0", mass=1.0, render_mode="rgb_array")
    ```

    * ``mass`` (physics, default 1.0; the paper uses 1..10): the rod's mass. Any finite value
      > 0 is accepted; anything else raises ``ValueError`` naming it.
    * ``render_mode``: ``None`` or ``"rgb_array"`` (a 500x500x3 uint8 picture drawn with Pillow).

    ``env.unwrapped.set_physics(mass=...)`` stages a new mass; it takes effect at the next
    ``reset()``, never mid-episode. The space is rebuilt on every reset, so ``reset(seed=s)``
    followed by the same actions reproduces a trajectory bit for bit.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    PHYSICS_DEFAULTS = {"mass": 1.0}

    GRAVITY = 10.0
    LENGTH = 1.0
    DT = 0.05
    SUBSTEPS = 5
    MAX_SPEED = 8.0
    MAX_TORQUE = 2.0

    def __init__(self, render_mode: str | None = None, **physics: Any):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.action_space = spaces.Box(
            -self.MAX_TORQUE, self.MAX_TORQUE, shape=(1,), dtype=np.float32
        )
        high = np.array([math.pi, self.MAX_SPEED], dtype=np.float32)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        self._space: pymunk.Space | None = None
        self._body: pymunk.Body | None = None
        self.state: np.ndarray | None = None
        self.last_u: float | None = None
        self._init_physics(**physics)

    # -- physics ---------------------------------------------------------------------------
    def _apply_physics(self, params: dict[str, float]) -> None:
        self.mass = params["mass"]
        half = 0.5 * self.LENGTH
        self._moment = pymunk.moment_for_segment(self.mass, (0.0, -half), (0.0, half), 0.0)

    def _build(self, theta: float, theta_dot: float) -> None:
        """A fresh space with the rod at angle ``theta``, rotating at ``theta_dot``."""
        space = pymunk.Space()
        space.gravity = (0.0, -self.GRAVITY)
        body = pymunk.Body(self.mass, self._moment)
        half = 0.5 * self.LENGTH
        # The body's origin is the rod's centre; the rod points from the pivot (world origin)
        # along (-sin theta, cos theta), so theta = 0 is upright and theta = body.angle.
        cx, cy = -math.sin(theta) * half, math.cos(theta) * half
        body.position = (cx, cy)
        body.angle = theta
        body.angular_velocity = theta_dot
        body.velocity = (-theta_dot * cy, theta_dot * cx)
        joint = pymunk.PivotJoint(space.static_body, body, (0.0, 0.0), (0.0, -half))
        space.add(body, joint)
        self._space, self._body = space, body

    def _read_state(self) -> np.ndarray:
        b = self._body
        return np.array([wrap_angle(b.angle), b.angular_velocity], dtype=np.float64)

    def _obs(self) -> np.ndarray:
        return self.state.astype(np.float32)

    # -- gym API ---------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._commit_physics()
        if options is not None and "state" in options:
            st = np.asarray(options["state"], dtype=np.float64)
            if st.shape != (2,) or not np.all(np.isfinite(st)):
                raise ValueError(f"options['state'] must be finite (theta, theta_dot), got {st!r}")
            theta, theta_dot = float(st[0]), float(np.clip(st[1], -self.MAX_SPEED, self.MAX_SPEED))
        else:
            theta = float(self.np_random.uniform(-math.pi, math.pi))
            theta_dot = float(self.np_random.uniform(-1.0, 1.0))
        self._build(theta, theta_dot)
        self.state = self._read_state()
        self.last_u = None
        return self._obs(), {}

    def step(self, action: Any):
        if self._space is None:
            raise RuntimeError("call reset() before step()")
        a = check_action(action, self.action_space.shape)
        u = min(max(float(a[0]), -self.MAX_TORQUE), self.MAX_TORQUE)
        th, thdot = float(self.state[0]), float(self.state[1])
        reward = -(th * th + 0.1 * thdot * thdot + 0.001 * u * u)

        space, body = self._space, self._body
        h = self.DT / self.SUBSTEPS
        vmax = self.MAX_SPEED
        for _ in range(self.SUBSTEPS):
            body.torque = u  # Chipmunk clears force and torque after every step
            space.step(h)
            w = body.angular_velocity
            if w > vmax or w < -vmax:
                w = math.copysign(vmax, w)
                # Clamping breaks the joint's own velocity solution, and left alone the rod's
                # centre then drifts off the pivot and spins on for free. So put the centre
                # back on the rod's circle and give it the velocity of a rigid rotation.
                half = 0.5 * self.LENGTH
                cx, cy = -math.sin(body.angle) * half, math.cos(body.angle) * half
                body.position = (cx, cy)
                body.angular_velocity = w
                body.velocity = (-w * cy, w * cx)
        self.state = self._read_state()
        self.last_u = u
        return self._obs(), float(reward), False, False, {}

    def render(self):
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without render_mode; use "
                'gymnasium.make("rgsc/PymunkPendulum-v0", render_mode="rgb_array")'
            )
            return None
        if self.state is None:
            raise RuntimeError("call reset() before render()")
        return _draw_pendulum(float(self.state[0]), self.mass, self.last_u, self.MAX_TORQUE)

    def close(self) -> None:
        self._space = None
        self._body = None


def _draw_pendulum(theta: float, mass: float, torque: float | None, max_torque: float):
    from PIL import Image, ImageDraw

    size = 500
    scale = size / 4.4  # the world from -2.2 to 2.2, as gym's pendulum picture
    c = size / 2.0

    def px(x: float, y: float) -> tuple[float, float]:
        return c + x * scale, c - y * scale

    img = Image.new("RGB", (size, size), (255, 255, 255))
    d = ImageDraw.Draw(img)
    tip = px(-math.sin(theta), math.cos(theta))
    pivot = px(0.0, 0.0)
    # Upright reference, dashed.
    for k in range(10):
        y0, y1 = 0.1 * k + 0.02, 0.1 * k + 0.07
        d.line([px(0.0, y0), px(0.0, y1)], fill=(170, 170, 170), width=2)
    # Applied torque: an arc around the pivot, longer for larger |u|.
    if torque:
        frac = max(-1.0, min(1.0, torque / max_torque))
        r = 0.35 * scale
        start = -90.0 - math.degrees(theta)  # PIL angles: degrees, clockwise from +x
        end = start - 120.0 * frac
        lo, hi = min(start, end), max(start, end)
        d.arc([c - r, c - r, c + r, c + r], lo, hi, fill=(60, 60, 200), width=4)
    d.line([pivot, tip], fill=(204, 77, 77), width=int(0.2 * scale))
    rb = (0.12 + 0.06 * mass ** (1.0 / 3.0)) * scale  # the bob grows with the mass
    shade = int(max(40, 200 - 16 * mass))
    d.ellipse([tip[0] - rb, tip[1] - rb, tip[0] + rb, tip[1] + rb], fill=(shade, 40, 40))
    rp = 0.05 * scale
    d.ellipse([c - rp, c - rp, c + rp, c + rp], fill=(0, 0, 0))
    return np.asarray(img, dtype=np.uint8).copy()
