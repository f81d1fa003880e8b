"""Figures 2–5: the four environments, drawn by their own renderers (``render_mode="rgb_array"``).

The paper shows each env at a random initialisation and at a successful completion (cart-pole:
one render). Here every figure is a 2 × 2 grid: the lightest and the heaviest setting of the
env's training grid (rows), at the start of the protocol's first test episode (its seed,
``EVAL_SEED``) and at the end of that episode driven by the env's reference controller
(:mod:`rgsc.controllers`), whatever that end is: a heavy pendulum may still be swinging. The
renderers draw with Pillow, so no display is needed, and the frames depend on nothing but the
code: the files rebuild byte for byte.
"""

from __future__ import annotations

from typing import NamedTuple

import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np

import rgsc  # noqa: F401  (registers the envs)
from rgsc.checks import check_choice
from rgsc.controllers import make_controller
from rgsc.evaluation import eval_seeds
from rgsc.experiments.profiles import get_experiment
from rgsc.reporting.context import ReportContext
from rgsc.reporting.figures import save_figure

#: figure -> (file stem, the grid whose training settings are drawn, the paper's caption)
ENV_FIGURES = {
    "fig2": ("fig2_pendulum", "table1", "Sample renders from Gym Pendulum-v0"),
    "fig3": ("fig3_pymunk_pendulum", "table6", "Sample renders from Unity Pendulum"),
    "fig4": ("fig4_cartpole", "table7", "Sample render from Gym CartPole-v1"),
    "fig5": ("fig5_ball_push", "table2", "Sample renders from Unity Ball-pushing"),
}


class Episode(NamedTuple):
    physics: dict[str, float]
    start: np.ndarray
    """The first frame, ``(H, W, 3)`` uint8."""
    end: np.ndarray
    """The last frame of the episode under the reference controller."""
    steps: int
    terminated: bool


def light_and_heavy(grid: str) -> list[dict[str, float]]:
    """The lightest and the heaviest training setting of ``grid`` (by total mass)."""
    settings = get_experiment(grid).train_settings
    return [
        min(settings, key=lambda s: sum(s.values())),
        max(settings, key=lambda s: sum(s.values())),
    ]


def controlled_episode(env_id: str, physics: dict[str, float], seed: int) -> Episode:
    """One episode from ``reset(seed)`` driven by the reference controller, first and last frame."""
    env = gym.make(env_id, render_mode="rgb_array", **physics)
    policy = make_controller(env_id, physics)
    obs, _ = env.reset(seed=seed)
    start = env.render()
    steps, terminated, truncated = 0, False, False
    while not (terminated or truncated):
        action = np.asarray(policy(np.asarray(obs, dtype=np.float32)[None]))[0]
        obs, _, terminated, truncated, _ = env.step(action)
        steps += 1
    end = env.render()
    env.close()
    return Episode(dict(physics), start, end, steps, bool(terminated))


def _setting(physics: dict[str, float]) -> str:
    return ", ".join(f"{k.replace('_', ' ')} {v:g}" for k, v in physics.items())


def env_figure(name: str, ctx: ReportContext) -> plt.Figure:
    """Figure ``name`` (``fig2`` … ``fig5``), saved as ``<figures>/<stem>.{png,svg}``."""
    stem, grid, caption = ENV_FIGURES[check_choice("environment figure", name, ENV_FIGURES)]
    env_id = get_experiment(grid).env_id
    seed = eval_seeds(1)[0]
    episodes = [controlled_episode(env_id, p, seed) for p in light_and_heavy(grid)]
    fig, axes = plt.subplots(2, 2, figsize=(6.4, 6.9), squeeze=False)
    for row, ep in zip(axes, episodes, strict=True):
        end = "fell" if ep.terminated else "end"
        titles = (
            f"{_setting(ep.physics)}: start",
            f"{end}, step {ep.steps} (reference controller)",
        )
        for ax, frame, title in zip(row, (ep.start, ep.end), titles, strict=True):
            ax.imshow(frame, interpolation="antialiased")
            ax.set_title(title, fontsize=8)
            ax.set_axis_off()
    fig.suptitle(
        f"Figure {name[3:]} (the paper's “{caption}”): {env_id}\nthe lightest and heaviest "
        "training setting, from the protocol's first test start",
        fontsize=9,
    )
    fig.tight_layout()
    save_figure(fig, ctx, stem)
    return fig
