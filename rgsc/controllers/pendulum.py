"""Model-based swing-up and balance for ``rgsc/Pendulum-v0`` and ``rgsc/PymunkPendulum-v0``.

The controller knows the true mass and the agent's torque limit (2) and acts on a batch of
observations like a trained policy. Both envs simulate ``θ̈ = a sin θ + b u`` with
``a = 3g/(2l) = 15``, ``b = 3/(m l²)`` and θ = 0 upright; the controller carries a model of
each engine's integrator:

* gym: one symplectic Euler step of 0.05 s (velocity first), exactly the env's;
* pymunk: five substeps of 0.01 s, position first (Chipmunk moves bodies, then updates
  velocities), plus an identified per-step velocity correction for the pivot joint
  (:data:`PYMUNK_CORRECTION`), which among other things dissipates about 0.05 rad/s per step
  at 7 rad/s (one pass through the bottom at that speed costs ~2.5 of the 30 units of
  normalised energy between bottom and top).

At every step, in this order:

1. **Balance** when it is safe. The LQR gain comes from the discrete Riccati equation on the
   model linearised at upright (``Q = diag(1, 0.1)``, ``R = 0.1``). A state is handed to it
   when it lies in half the LQR's unsaturated invariant ellipse, or when the saturated closed
   loop, simulated on the model for 60 steps (3 s), stays within 0.6 rad and ends within
   0.05 rad and 0.3 rad/s of upright. The simulation *is* the region of attraction of the
   saturated LQR under the model, which at mass 10 (motor 0.6 rad/s² against gravity
   15 sin θ) is a sliver around the stable manifold of upright.
2. **Energy control** otherwise, towards upright energy. While full torque of either sign
   cannot bring the regulated energy up to ``a`` within this step, pump at full torque with
   the phase-lead rule ``u = u_max sign(θ̇ + c h a sin θ)`` (the sign of the velocity ``c``
   steps of free fall ahead; a torque acts through the velocity *after* the step's kick, so
   switching shortly before the velocity reverses pumps faster than ``sign θ̇``). ``c = 1.5``
   for both engines: the best single lead on the protocol's start states at masses 4–10
   (gym) and at mass 4 (pymunk). Once the target is within reach, choose the torque that
   puts the regulated energy exactly at ``a``; above ``a`` the same choice brakes.

   - gym: the regulated energy is the next state's *shadow* energy ``ẽ``, which gym's
     integrator conserves (:mod:`rgsc.controllers.energy`); the torque is picked from a grid
     of 41 levels in ``[−2, 2]``.
   - pymunk: energy is not conserved in fast swings, so the regulated quantity is the
     *arrival energy*, the mechanical energy where a torque-free coast of 30 steps (model)
     from the next state comes closest to upright; the torque solves arrival = ``a`` by two
     regula-falsi steps. A coast that reaches 98 % of the 8 rad/s speed limit counts as
     overshooting: rods that hit the limit in pymunk drift off the pivot and keep spinning
     at 8 rad/s without torque, so the controller never lets it happen, and with no torque
     bracketing the target it brakes at full torque against θ̇.

On gym the pumping reaches upright energy exactly as fast as the physical bound
(:func:`rgsc.controllers.swing_up.steps_to_energy`) on most of the protocol's start states and
within about 6 % on the rest, never faster (checked in the tests).
"""

from __future__ import annotations

import numpy as np

from rgsc.checks import check_choice, check_positive
from rgsc.controllers.energy import A_GRAV, _e_shadow
from rgsc.envs.pendulum import DT, LENGTH, MAX_SPEED, MAX_TORQUE, pendulum_dynamics

ENGINES = {"rgsc/Pendulum-v0": "gym", "rgsc/PymunkPendulum-v0": "pymunk"}

#: Identified per-step velocity correction of pymunk's pendulum over the ideal integrator,
#: ``Δθ̇ = Σ c_i f_i(θ, θ̇, u, m)`` with features ``(θ̇³, θ̇, sin θ, θ̇² sin θ, u/m, sin θ cos θ,
#: u cos θ / m)`` at the start of the step: least squares on 11 000 steps of random-torque
#: trajectories at masses 1–10 (residual std 0.015 -> 0.002 rad/s). The ``θ̇³`` term is the
#: pivot joint's dissipation: about 0.05 rad/s per step at 7 rad/s.
PYMUNK_CORRECTION = (-1.38e-4, 1.0735e-3, -4.1154e-3, -3.768e-4, -4.34e-4, -1.8998e-3, 3.075e-4)


def _clip_speed(thd):
    return np.minimum(np.maximum(thd, -MAX_SPEED), MAX_SPEED)


def _pymunk_correction(th, thd, u, mass):
    c = PYMUNK_CORRECTION
    s, co = np.sin(th), np.cos(th)
    um = u / mass
    return (
        c[0] * thd**3 + c[1] * thd + c[2] * s + c[3] * s * thd**2 + c[4] * um + c[5] * s * co
    ) + c[6] * co * um


#: The balance region lies within this angle of upright (rad).
_CATCH_ANGLE = 0.6

#: pymunk coasts reaching this fraction of the speed limit count as overshooting.
_SPEED_MARGIN = 0.98
#: ... and get this (finite, for the root finding) arrival energy.
_OVERSHOOT = 10.0 * A_GRAV

#: engine -> (substeps per 0.05 s env step, phase lead ``c`` of the pumping rule)
_ENGINE_MODEL = {"gym": (1, 1.5), "pymunk": (5, 1.5)}


class PendulumController:
    """Energy-shaping swing-up plus LQR balance for one mass; ``policy(obs) -> torques``.

    ``engine`` is ``"gym"`` (observations ``(cos θ, sin θ, θ̇)``) or ``"pymunk"`` (``(θ, θ̇)``).
    """

    def __init__(
        self,
        mass: float,
        engine: str = "gym",
        *,
        lqr_weights: tuple[float, float, float] = (1.0, 0.1, 0.1),
        catch_steps: int = 60,
        coast_steps: int = 30,
        lead: float | None = None,
        pump_leads: tuple[float, ...] = (1.5, 1.0, 2.0, 3.0, 4.0, 0.5),
        pump_horizon: int = 100,
    ):
        check_choice("pendulum engine", engine, _ENGINE_MODEL)
        self.mass = check_positive("mass", mass)
        self.engine = engine
        self.u_max = MAX_TORQUE
        self.b = 3.0 / (self.mass * LENGTH**2)
        self.substeps, default_lead = _ENGINE_MODEL[engine]
        self.h = DT / self.substeps
        self.lead = float(default_lead if lead is None else lead)
        self.catch_steps = int(catch_steps)
        self.coast_steps = int(coast_steps)
        self.pump_leads = tuple(float(c) for c in pump_leads)
        self.pump_horizon = int(pump_horizon)
        if self.engine == "gym":
            self._curve = self._pumping_curve()
        self.levels = np.linspace(-self.u_max, self.u_max, 41)
        self.K = self._lqr_gain(*lqr_weights)

    # -- model -----------------------------------------------------------------------------
    def model_step(self, th: np.ndarray, thd: np.ndarray, u: np.ndarray):
        """One env step of the internal model of the engine's integrator."""
        if self.engine == "gym":  # the env's own step, in float64 (velocity, then position)
            return pendulum_dynamics(th, thd, u, self.b)
        # Chipmunk moves bodies first, then updates velocities; plus the identified
        # correction for its pivot joint (see PYMUNK_CORRECTION).
        corr = _pymunk_correction(th, thd, u, self.mass)
        for _ in range(self.substeps):
            th = th + self.h * thd
            thd = _clip_speed(thd + self.h * (A_GRAV * np.sin(th) + self.b * u))
        return th, thd + corr

    def _lqr_gain(self, q_th: float, q_thd: float, r: float) -> np.ndarray:
        eps = 1e-6
        z = np.zeros(1)
        A = np.empty((2, 2))
        for j in range(2):
            x = np.zeros(2)
            x[j] = eps
            A[:, j] = np.concatenate(self.model_step(z + x[0], z + x[1], z)) / eps
        B = np.concatenate(self.model_step(z, z, z + eps)).reshape(2, 1) / eps
        import scipy.linalg  # here: a report with its ceilings cached never builds one

        P = scipy.linalg.solve_discrete_are(A, B, np.diag([q_th, q_thd]), np.array([[r]]))
        K = np.linalg.solve(B.T @ P @ B + r, B.T @ P @ A).ravel()
        # Inside {x' P x < c}, c = u_max² / (K P⁻¹ K'), the LQR torque stays unsaturated and the
        # linear closed loop is invariant: half of it is used as a shortcut around the check.
        self.P = P
        self.c_safe = 0.5 * self.u_max**2 / float(K @ np.linalg.solve(P, K))
        return K

    def energy(self, th: np.ndarray, thd: np.ndarray) -> np.ndarray:
        """Normalised shadow energy of the internal model's integrator (upright: ``a``)."""
        return _e_shadow(th, thd, self.h if self.engine == "gym" else 0.0)

    # -- policy ----------------------------------------------------------------------------
    def state(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        obs = np.asarray(obs, dtype=np.float64)
        if self.engine == "gym":
            return np.arctan2(obs[:, 1], obs[:, 0]), obs[:, 2]
        return obs[:, 0], obs[:, 1]

    def _lqr(self, th: np.ndarray, thd: np.ndarray) -> np.ndarray:
        u = -(self.K[0] * th + self.K[1] * thd)
        return np.minimum(np.maximum(u, -self.u_max), self.u_max)

    def catchable(self, th: np.ndarray, thd: np.ndarray) -> np.ndarray:
        """Whether the saturated LQR, simulated on the model, brings the state to upright."""
        th = (th + np.pi) % (2 * np.pi) - np.pi
        out = np.zeros(np.shape(th), dtype=bool)
        P = self.P
        v = P[0, 0] * th * th + 2 * P[0, 1] * th * thd + P[1, 1] * thd * thd
        out[v < self.c_safe] = True
        idx = np.flatnonzero((np.abs(th) < _CATCH_ANGLE) & ~out)
        if idx.size == 0:
            return out
        th, thd = th[idx], thd[idx]
        ok = np.ones(idx.size, dtype=bool)
        for _ in range(self.catch_steps):
            th, thd = self.model_step(th, thd, self._lqr(th, thd))
            ok &= np.abs(th) < _CATCH_ANGLE
        out[idx] = ok & (np.abs(th) < 0.05) & (np.abs(thd) < 0.3)
        return out

    def energy_control(self, th: np.ndarray, thd: np.ndarray) -> np.ndarray:
        """Full-torque pumping until upright energy is one step away, then exact regulation.

        gym: the regulated quantity is the next state's shadow energy, which free motion
        conserves. pymunk dissipates energy in fast swings, so the regulated quantity is the
        *arrival* energy: the energy at the highest point of a torque-free coast of
        ``coast_steps`` steps from the next state.
        """
        target = A_GRAV
        out = self.pump(th, thd)
        # Members that full torque (either sign) can bring to the target need regulation.
        ends = np.array([-self.u_max, self.u_max])[None, :]
        e_ends = self._next_energy(th[:, None], thd[:, None], ends)
        need = e_ends.max(axis=1) >= target
        if not need.any():
            return out
        th, thd, e_ends = th[need], thd[need], e_ends[need]
        if self.engine == "gym":  # cheap: search a grid of torques
            e_next = self._next_energy(th[:, None], thd[:, None], self.levels[None, :])
            out[need] = self.levels[np.argmin(np.abs(e_next - target), axis=1)]
            return out
        # pymunk (a coast per candidate): regula falsi on u ↦ arrival energy, nearly linear.
        # Without a bracket (both ends above the target) brake: full torque against θ̇. (Near
        # the speed limit the arrival energy hardly depends on this step's torque.)
        u = np.where(thd >= 0.0, -self.u_max, self.u_max)
        br = np.flatnonzero(e_ends.min(axis=1) < target)
        if br.size:
            lo, hi = np.full(br.size, -self.u_max), np.full(br.size, self.u_max)
            e_lo, e_hi = e_ends[br, 0], e_ends[br, 1]
            for _ in range(2):
                gap = e_hi - e_lo
                gap = np.where(np.abs(gap) > 1e-12, gap, 1e-12)
                x = lo + (target - e_lo) * (hi - lo) / gap
                x = np.minimum(np.maximum(x, -self.u_max), self.u_max)
                e_x = self._next_energy(th[br], thd[br], x)
                same = (e_x - target) * (e_lo - target) > 0
                lo, e_lo = np.where(same, x, lo), np.where(same, e_x, e_lo)
                hi, e_hi = np.where(same, hi, x), np.where(same, e_hi, e_x)
            u[br] = x
        out[need] = u
        return out

    def _lead_rule(self, th, thd, lead):
        return np.where(thd + lead * DT * A_GRAV * np.sin(th) >= 0.0, self.u_max, -self.u_max)

    def pump(self, th: np.ndarray, thd: np.ndarray) -> np.ndarray:
        """Full-torque pumping: the phase-lead rule, or (gym) the best of several by rollout."""
        out = self._lead_rule(th, thd, self.lead)
        if self.engine != "gym" or not self.pump_leads:
            return out
        # Only where upright energy may be near: the default rule's steps from this energy to
        # upright energy, from its pumping curve, at most 1.5 horizons (plus a margin).
        todo = np.flatnonzero(self._steps_left(self.energy(th, thd)) <= 1.5 * self.pump_horizon)
        if todo.size:
            out[todo] = self._pump_rollout(th[todo], thd[todo])
        return out

    def _pumping_curve(self) -> np.ndarray:
        """Running max of ẽ while the default rule pumps from the bottom, per step."""
        th, thd = np.array([np.pi - 1e-3]), np.array([0.0])
        e = [self.energy(th, thd)[0]]
        for _ in range(20_000):
            th, thd = self.model_step(th, thd, self._lead_rule(th, thd, self.lead))
            e.append(self.energy(th, thd)[0])
            if e[-1] >= A_GRAV:
                break
        return np.maximum.accumulate(np.array(e))

    def _steps_left(self, e: np.ndarray) -> np.ndarray:
        curve = self._curve
        t_e = np.searchsorted(curve, e)  # steps the default rule takes to reach e
        return (len(curve) - 1) - t_e

    def _pump_rollout(self, th: np.ndarray, thd: np.ndarray) -> np.ndarray:
        # Rollout: follow each lead rule on the (exact) model for up to ``pump_horizon`` steps
        # and take the first action of the rule that reaches upright energy first; if none
        # does within the horizon, the first listed rule (the default lead) acts.
        leads = np.asarray(self.pump_leads, dtype=np.float64)
        n, k = len(th), len(leads)
        rth, rthd = np.repeat(th, k), np.repeat(thd, k)
        lead = np.tile(leads, n)
        first_u = self._lead_rule(rth, rthd, lead)
        H = self.pump_horizon
        hit = np.full(n * k, np.inf)
        u = first_u
        for t in range(H):
            rth, rthd = self.model_step(rth, rthd, u)
            hit = np.where((self.energy(rth, rthd) >= A_GRAV) & (hit > t + 1), t + 1, hit)
            if np.isfinite(hit).reshape(n, k).any(axis=1).all():
                break
            u = self._lead_rule(rth, rthd, lead)
        best = np.argmin(hit.reshape(n, k), axis=1)  # all inf: index 0, the default
        return first_u.reshape(n, k)[np.arange(n), best]

    def _next_energy(self, th: np.ndarray, thd: np.ndarray, u: np.ndarray) -> np.ndarray:
        nth, nthd = self.model_step(th, thd, u)
        if self.engine == "gym":
            return self.energy(nth, nthd)
        return self.arrival_energy(nth, nthd)

    def arrival_energy(self, th: np.ndarray, thd: np.ndarray) -> np.ndarray:
        """Mechanical energy where a torque-free coast comes closest to upright.

        A coast that reaches the speed limit counts as overshooting (:data:`_OVERSHOOT`): in
        pymunk the limit is reached at the bottom just above upright energy, and a rod spun
        against it drifts off its pivot and keeps spinning, so it is never worth it.
        """
        best = np.full(np.shape(th), np.inf)
        e_arr = np.zeros(np.shape(th))
        zero = np.zeros(np.shape(th))
        fast = np.zeros(np.shape(th), dtype=bool)
        for _ in range(self.coast_steps):
            dev = np.abs((th + np.pi) % (2 * np.pi) - np.pi)
            closer = dev < best
            best = np.where(closer, dev, best)
            e_arr = np.where(closer, _e_shadow(th, thd, 0.0), e_arr)
            fast |= np.abs(thd) >= _SPEED_MARGIN * MAX_SPEED
            th, thd = self.model_step(th, thd, zero)
        return np.where(fast, _OVERSHOOT, e_arr)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        if obs.ndim == 1:
            obs = obs[None]
        th, thd = self.state(obs)
        th = (th + np.pi) % (2 * np.pi) - np.pi
        u = np.where(self.catchable(th, thd), self._lqr(th, thd), self.energy_control(th, thd))
        return u.astype(np.float32).reshape(-1, 1)
