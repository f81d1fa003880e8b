"""Push a ball to a goal on a walled plane, simulated by pymunk: the paper's Unity ball-pushing
task (Appendix A), rebuilt in 2-D."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pymunk
from gymnasium import spaces

from rgsc.checks import check_nonnegative
from rgsc.envs.base import PhysicsMixin, check_action


class BallPushEnv(PhysicsMixin, gym.Env):
    r"""
    ## Description

    A top-down view of a flat, walled plane (no gravity in the plane). A ball of mass ``mass``
    starts at a random point; the agent pushes it with a bounded 2-D force and must bring it to
    a random goal, where it should stop. This is the paper's custom Unity ball-pushing task
    rebuilt with pymunk (Chipmunk2D): the ball is a dynamic ``pymunk.Circle`` body, the walls
    are static segments it bounces off, and floor resistance is linear drag.

    The constants are chosen so that (i) errors come out on the paper's scale and (ii) a
    competent controller can solve the task for every mass in the paper's range 2..10:

    * **Plane 10 x 10** (walls' inner faces at ``x, y = +-5``), **ball radius 0.5**: a default
      Unity plane and sphere. Start and goal are uniform in ``[-4, 4]**2``, so their mean
      distance is about 4.2; a policy that does nothing or pushes the wrong way scores
      errors of about 4..5, as the paper's worst (PER, ~4.7, Table 5), while its best policies
      reach about 0.2 (Table 2), i.e. under half a ball radius.
    * **Maximum force 10** (``action * 10``) and **drag 0.5 /s** (``pymunk.Space.damping =
      exp(-0.5)``: each second the ball keeps ``exp(-0.5)`` of its velocity, the analogue of
      Unity's ``Rigidbody.drag``, a deceleration independent of the mass). The peak
      acceleration is ``10 / mass``: 5 units/s**2 at mass 2, 1 unit/s**2 at mass 10, and the
      top speed ``10 / (0.5 * mass)``: 10 units/s at mass 2, 2 units/s at mass 10. Mass so
      changes the dynamics five-fold over the paper's range: a light ball is quick but easy
      to overshoot, a heavy one sluggish.
    * **200 steps of 0.05 s** (10 s). A mass-aware PD controller brings every ball within
      0.2 of the goal in at most about 125 steps at mass 10 (about 75 at mass 2) and parks it
      there, so the episode leaves room for a learned policy yet ends well after a good one
      has arrived.
    * Speed is capped at 10 units/s after every substep (at masses >= 2 the drag keeps the
      ball below it; it only binds for lighter balls), so that with 4 substeps of 0.0125 s
      the ball moves at most 0.125 per substep and can never tunnel through a wall.

    The paper's error metric is the ball's Euclidean distance from the goal at the end of the
    episode; ``info["distance"]`` reports the current distance at reset and after every step.

    ## Action Space

    ``Box(-1.0, 1.0, (2,), float32)``: the force on the ball in units of the maximum force 10,
    ``(F_x, F_y) = 10 * action``, applied at its centre for the whole step. Actions outside
    the bounds are clipped. An action of the wrong shape or with non-finite entries raises
    ``ValueError``.

    ## Observation Space

    ``Box(float32)`` of shape ``(6,)``, the paper's state:

    | Num | Observation                 | Min   | Max  |
    |-----|-----------------------------|-------|------|
    | 0   | ``x_goal``                  | -5.0  | 5.0  |
    | 1   | ``y_goal``                  | -5.0  | 5.0  |
    | 2   | ``x_ball``                  | -5.0  | 5.0  |
    | 3   | ``y_ball``                  | -5.0  | 5.0  |
    | 4   | ``vx_ball`` (units/s)       | -10.0 | 10.0 |
    | 5   | ``vy_ball`` (units/s)       | -10.0 | 10.0 |

    ## Rewards

    Dense: ``r = -distance - 0.01 * |action|**2``, with ``distance`` the ball-goal distance
    after the step (plane units) and ``action`` the clipped action. The action cost is small
    (at most 0.02 a step) and discourages needless pushing once the ball is at the goal.

    ## Starting State

    Ball and goal positions independently uniform in ``[-4, 4]**2`` from ``self.np_random``;
    the ball at rest. ``reset`` also accepts ``options={"ball": (x, y), "goal": (x, y)}``
    (either or both) to place them, each inside ``[-4.5, 4.5]**2``.

    ## Episode End

    No early termination (the ball should stop at the goal, not merely touch it); the
    registered id ``rgsc/BallPush-v0`` truncates after 200 steps.

    ## Arguments

    ```python
    gymnasium.make("rgsc/BallPush-v0", mass=2.0, render_mode="rgb_array")
    ```

    * ``mass`` (physics, default 2.0; the paper uses 2..10): the ball's mass. Any finite value
      > 0 is accepted; anything else raises ``ValueError`` naming it. It is the only physics
      key, as in the paper.
    * ``drag`` (constructor keyword, default 0.5, per second, >= 0): the floor's linear drag.
      Fixed for the env's lifetime; not a physics key and not staged.
    * ``render_mode``: ``None`` or ``"rgb_array"`` (a 500x500x3 uint8 picture drawn with
      Pillow; the ball is shaded darker the heavier it is).

    ``env.unwrapped.set_physics(mass=...)`` stages a new mass; it takes effect at the next
    ``reset()``, never mid-episode. The space is rebuilt on every reset, so ``reset(seed=s)``
    followed by the same actions reproduces a trajectory bit for bit.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    PHYSICS_DEFAULTS = {"mass": 2.0}

    HALF_SIZE = 5.0
    BALL_RADIUS = 0.5
    START_HALF = 4.0
    MAX_FORCE = 10.0
    MAX_SPEED = 10.0
    DT = 0.05
    SUBSTEPS = 4
    ACTION_COST = 0.01
    ELASTICITY = 0.5
    FRICTION = 0.5

    def __init__(self, render_mode: str | None = None, drag: float = 0.5, **physics: Any):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.drag = check_nonnegative("drag", drag)
        self.render_mode = render_mode
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        L, V = self.HALF_SIZE, self.MAX_SPEED
        high = np.array([L, L, L, L, V, V], dtype=np.float32)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        self._space: pymunk.Space | None = None
        self._ball: pymunk.Body | None = None
        self.goal = np.zeros(2)
        self.last_action: np.ndarray | None = None
        self._init_physics(**physics)

    # -- physics ---------------------------------------------------------------------------
    def _apply_physics(self, params: dict[str, float]) -> None:
        self.mass = params["mass"]
        self._moment = pymunk.moment_for_circle(self.mass, 0.0, self.BALL_RADIUS)

    def _build(self, ball_xy: tuple[float, float]) -> None:
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.damping = math.exp(-self.drag)  # velocity kept after one second
        ball = pymunk.Body(self.mass, self._moment)
        ball.position = ball_xy
        shape = pymunk.Circle(ball, self.BALL_RADIUS)
        shape.elasticity = self.ELASTICITY
        shape.friction = self.FRICTION
        # Walls: thick static segments whose inner faces are at +-HALF_SIZE.
        r = 0.5
        c = self.HALF_SIZE + r
        walls = []
        for a, b in (
            ((-c, -c), (c, -c)),
            ((c, -c), (c, c)),
            ((c, c), (-c, c)),
            ((-c, c), (-c, -c)),
        ):
            w = pymunk.Segment(space.static_body, a, b, r)
            w.elasticity = self.ELASTICITY
            w.friction = self.FRICTION
            walls.append(w)
        space.add(ball, shape, *walls)
        self._space, self._ball = space, ball

    def _obs_info(self) -> tuple[np.ndarray, float]:
        (x, y), (vx, vy) = self._ball.position, self._ball.velocity
        gx, gy = float(self.goal[0]), float(self.goal[1])
        obs = np.array([gx, gy, x, y, vx, vy], dtype=np.float32)
        return obs, math.hypot(x - gx, y - gy)

    def _point_option(self, options: dict[str, Any], key: str) -> tuple[float, float] | None:
        if key not in options:
            return None
        p = np.asarray(options[key], dtype=np.float64)
        lim = self.HALF_SIZE - self.BALL_RADIUS
        if p.shape != (2,) or not np.all(np.isfinite(p)) or np.any(np.abs(p) > lim):
            raise ValueError(
                f"options[{key!r}] must be a point inside [-{lim}, {lim}]^2, got {p!r}"
            )
        return float(p[0]), float(p[1])

    # -- gym API ---------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._commit_physics()
        opts = options or {}
        # Always draw both, so a given seed places the ball the same whatever the options.
        h = self.START_HALF
        ball = self.np_random.uniform(-h, h, size=2)
        goal = self.np_random.uniform(-h, h, size=2)
        ball_xy = self._point_option(opts, "ball") or (float(ball[0]), float(ball[1]))
        goal_xy = self._point_option(opts, "goal") or (float(goal[0]), float(goal[1]))
        self.goal = np.array(goal_xy, dtype=np.float64)
        self._build(ball_xy)
        self.last_action = None
        obs, dist = self._obs_info()
        return obs, {"distance": dist}

    def step(self, action: Any):
        if self._space is None:
            raise RuntimeError("call reset() before step()")
        a = check_action(action, self.action_space.shape)
        ax = min(max(float(a[0]), -1.0), 1.0)
        ay = min(max(float(a[1]), -1.0), 1.0)
        force = (ax * self.MAX_FORCE, ay * self.MAX_FORCE)
        space, ball = self._space, self._ball
        h = self.DT / self.SUBSTEPS
        vmax = self.MAX_SPEED
        for _ in range(self.SUBSTEPS):
            ball.force = force  # Chipmunk clears the force after every step
            space.step(h)
            vx, vy = ball.velocity
            speed = math.hypot(vx, vy)
            if speed > vmax:
                k = vmax / speed
                ball.velocity = (vx * k, vy * k)
        self.last_action = np.array([ax, ay])
        obs, dist = self._obs_info()
        reward = -dist - self.ACTION_COST * (ax * ax + ay * ay)
        return obs, float(reward), False, False, {"distance": dist}

    def render(self):
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without render_mode; use "
                'gymnasium.make("rgsc/BallPush-v0", render_mode="rgb_array")'
            )
            return None
        if self._space is None:
            raise RuntimeError("call reset() before render()")
        x, y = self._ball.position
        return _draw_ball_push(
            (x, y), tuple(self.goal), self.mass, self.last_action, self.HALF_SIZE, self.BALL_RADIUS
        )

    def close(self) -> None:
        self._space = None
        self._ball = None


def _draw_ball_push(ball, goal, mass, action, half, radius):
    from PIL import Image, ImageDraw

    size = 500
    margin = 25
    scale = (size - 2 * margin) / (2.0 * half)

    def px(x: float, y: float) -> tuple[float, float]:
        return size / 2.0 + x * scale, size / 2.0 - y * scale

    img = Image.new("RGB", (size, size), (90, 90, 90))  # walls
    d = ImageDraw.Draw(img)
    d.rectangle([px(-half, half), px(half, -half)], fill=(235, 235, 225))  # floor
    for k in range(-int(half) + 1, int(half)):  # unit grid
        d.line([px(k, -half), px(k, half)], fill=(215, 215, 205), width=1)
        d.line([px(-half, k), px(half, k)], fill=(215, 215, 205), width=1)
    # Goal: a green ring with a cross.
    gx, gy = px(*goal)
    rg = 0.35 * scale
    d.ellipse([gx - rg, gy - rg, gx + rg, gy + rg], outline=(30, 160, 60), width=4)
    d.line([gx - rg, gy, gx + rg, gy], fill=(30, 160, 60), width=3)
    d.line([gx, gy - rg, gx, gy + rg], fill=(30, 160, 60), width=3)
    # Ball: blue, darker the heavier (mass 2 light, 10 dark).
    bx, by = px(*ball)
    rb = radius * scale
    t = min(1.0, max(0.0, (mass - 1.0) / 10.0))
    fill = (int(120 - 100 * t), int(170 - 140 * t), int(255 - 120 * t))
    d.ellipse([bx - rb, by - rb, bx + rb, by + rb], fill=fill, outline=(0, 0, 0), width=2)
    # The applied force, an arrow from the ball's centre.
    if action is not None and (action[0] or action[1]):
        ex, ey = px(ball[0] + 1.2 * action[0], ball[1] + 1.2 * action[1])
        d.line([bx, by, ex, ey], fill=(220, 60, 40), width=4)
        ang = math.atan2(ey - by, ex - bx)
        head = 10.0
        for s in (2.6, -2.6):
            d.line(
                [ex, ey, ex + head * math.cos(ang + s), ey + head * math.sin(ang + s)],
                fill=(220, 60, 40),
                width=4,
            )
    return np.asarray(img, dtype=np.uint8).copy()
