"""The policy explorer (notebook 15): watch one saved policy on one test setting, and see why
the protocol passes or fails it.

:func:`explore` picks a run by table, training setting (or method) and seed, plays it with
:func:`rgsc.play.record` on a test setting for any number of steps, and runs the same policy
from the protocol's test starts (:func:`rgsc.evaluation.eval_seeds`) through
:func:`rgsc.rollout.rollout` with the time limit lifted, for the printed episode length (300
steps) and for the longer one of :func:`rgsc.protocols.feasible_T`. :meth:`Exploration.animation`
shows the episode inline (a GIF in a data URI, so it survives the HTML report) and writes it to
``<figures>/explore_policy.gif``; :meth:`Exploration.figure` draws the deviation from upright
against time with the protocol's window (the last 100 steps) and its 15° threshold.

Where the chosen run or its saved actor is not in the store (``quick`` keeps no actors), the
reference controller of :mod:`rgsc.controllers` plays instead, and every output says so.
:func:`controls` adds ipywidgets controls when the notebook is open in a live Jupyter frontend.
"""

from __future__ import annotations

import base64
import html
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from rgsc import play
from rgsc.agents.policy import has_policy, torch_threads
from rgsc.envs import ENVS, physics_keys
from rgsc.evaluation import N_EPISODES, PENDULUM_ENVS, THRESHOLD_DEG, WINDOW, eval_seeds
from rgsc.reporting.context import ReportContext
from rgsc.reporting.figures import save_figure
from rgsc.rollout import rollout

GIF_STEM = "explore_policy"
FIGURE_STEM = "explore_policy_deviation"
#: The longer episode where :func:`rgsc.protocols.feasible_T` has no answer (not a pendulum).
LONG_T = 600


def long_T(env_id: str) -> int:
    """The longer test episode drawn beside the printed one: the feasible T of
    :mod:`rgsc.protocols` for a pendulum (600 gym, 800 pymunk), else :data:`LONG_T`."""
    if env_id in PENDULUM_ENVS.values():
        from rgsc.protocols import feasible_T

        return int(feasible_T(env_id) or LONG_T)
    return LONG_T


@dataclass
class Exploration:
    """One policy, one test setting: its animated episode and its protocol episodes."""

    ctx: ReportContext
    table: str
    env_id: str
    choice: str
    """What was asked for, in words: table, method or training setting, seed."""
    run: Path | None
    """The run played; None when the reference controller stands in."""
    note: str
    recording: play.Recording
    physics: dict[str, float]
    Ts: tuple[int, ...]
    """The episode lengths the protocol is read at: (300, the longer T)."""
    values: np.ndarray
    """``(N_EPISODES, max(Ts) + 1)`` per-state quantity of :func:`rgsc.play.measure` from the
    protocol's test starts (0 the start)."""
    terminated: np.ndarray
    """``(N_EPISODES,)`` the step each episode terminated at (cart-pole), else 0."""
    episode: int
    fps: float
    _gif: bytes | None = field(default=None, repr=False)

    @property
    def pendulum(self) -> bool:
        return self.env_id in PENDULUM_ENVS.values()

    @property
    def who(self) -> str:
        return f"run {self.run.name}" if self.run is not None else "the reference controller"

    def _setting(self) -> str:
        return ", ".join(f"{k.replace('_', ' ')} {v:g}" for k, v in self.physics.items())

    # -- the protocol, read from the episodes -----------------------------------------------
    def summary(self) -> pd.DataFrame:
        """Per episode length T and test start: the max over the window, the mean over starts
        and the verdict (pendulums: mean below 15°); other envs: the last value."""
        rows = []
        for T in self.Ts:
            for j in range(len(self.values)):
                v = self.values[j]
                if self.pendulum:
                    rows.append({"T": T, "start": j, "window_max_deg": play.window_max(v, T)})
                else:
                    rows.append({"T": T, "start": j, "final": float(v[T])})
        df = pd.DataFrame(rows)
        col = "window_max_deg" if self.pendulum else "final"
        out = df.pivot(index="T", columns="start", values=col)
        out.columns = [f"start {j}" for j in out.columns]
        out["mean"] = out.mean(axis=1)
        if self.pendulum:
            out["passes"] = out["mean"] < THRESHOLD_DEG
        return out.round(2)

    def _repr_html_(self) -> str:
        items = {
            "asked for": self.choice,
            "plays": self.who + (f" ({self.run})" if self.run is not None else ""),
            "test setting": self._setting() or "env defaults",
            "animated episode": f"{self.recording.n_steps} steps from the protocol's test "
            f"start {self.episode} (reset seed {self.recording.seed})",
            "profile": self.ctx.profile,
        }
        if self.note:
            items["note"] = self.note
        rows = "".join(
            f"<tr><th style='text-align:left'>{html.escape(k)}</th>"
            f"<td style='text-align:left'>{html.escape(str(v))}</td></tr>"
            for k, v in items.items()
        )
        return f"<table>{rows}</table>"

    # -- the animation ----------------------------------------------------------------------
    def gif(self) -> bytes:
        if self._gif is None:
            self._gif = play.gif_bytes(self.recording.frames, self.fps)
        return self._gif

    def save(self) -> Path:
        """Write the animation to ``<figures>/explore_policy.gif`` (atomically)."""
        return play.write_bytes(self.ctx.figures_dir / f"{GIF_STEM}.gif", self.gif())

    def animation(self):
        """The episode inline, as an ``<img>`` holding the GIF (it survives nbconvert's HTML);
        also written to ``<figures>/explore_policy.gif``."""
        from IPython.display import HTML

        self.save()
        data = base64.b64encode(self.gif()).decode("ascii")
        rec = self.recording
        alt = (f"{self.who} on {self.env_id} ({self._setting()}): {rec.n_steps} steps, "
               f"{len(rec.frames)} frames")  # fmt: skip
        return HTML(
            f'<figure style="margin:0"><img class="rgsc-animation" alt="{html.escape(alt)}" '
            f'src="data:image/gif;base64,{data}" width="{rec.frames[0].shape[1]}">'
            f"<figcaption>{html.escape(alt)}; {self.fps:g} frames per second</figcaption>"
            "</figure>"
        )

    # -- the deviation figure ---------------------------------------------------------------
    def figure(self) -> plt.Figure:
        """The protocol's quantity against time from its test starts, one panel per episode
        length T, with the window (last 100 steps) and the threshold; saved as
        ``<figures>/explore_policy_deviation.{png,svg}``."""
        name, ylabel = play.measure_of(self.env_id)
        fig, axes = plt.subplots(1, len(self.Ts), figsize=(5.2 * len(self.Ts), 3.4), squeeze=False)
        summary = self.summary()
        other = 1 if self.episode == 0 else 0  # the one other start that gets a legend entry
        labels = {self.episode: "the animated start", other: "the other starts"}
        for ax, T in zip(axes[0], self.Ts, strict=True):
            t = np.arange(T + 1)
            for j, v in enumerate(self.values):
                mine = j == self.episode
                ax.plot(t, v[: T + 1], lw=1.6 if mine else 0.8, alpha=1 if mine else 0.55,
                        color="C3" if mine else "C0", label=labels.get(j))  # fmt: skip
            if self.pendulum:
                ax.axvspan(T - WINDOW, T, color="0.85", zorder=0, label=f"window: last {WINDOW}")
                ax.axhline(THRESHOLD_DEG, color="k", ls="--", lw=1, label=f"{THRESHOLD_DEG:g}°")
                mean = summary.loc[T, "mean"]
                verdict = "passes" if mean < THRESHOLD_DEG else "fails"
                ax.set_title(f"T = {T}: mean of the {len(self.values)} window maxima "
                             f"{mean:.1f}° → {verdict}", fontsize=9)  # fmt: skip
                ax.set_ylim(0, 185)
                ax.set_yticks([0, THRESHOLD_DEG, 45, 90, 135, 180])
            else:
                ax.set_title(f"T = {T}", fontsize=9)
            ax.set_xlim(0, T)
            ax.set_xlabel("step")
            ax.set_ylabel(ylabel)
        axes[0][-1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1), frameon=False)
        fig.suptitle(
            f"{self.who} on {self.env_id}, {self._setting() or 'env defaults'}: the protocol's "
            f"{len(self.values)} test starts" + (f"\n{self.note}" if self.note else ""),
            fontsize=9,
        )
        fig.tight_layout()
        save_figure(fig, self.ctx, FIGURE_STEM)
        return fig


def _choose(ctx: ReportContext, table: str, trained_on: str, method: str, seed: int):
    """(run folder or None, note): the run asked for, if the store has its saved actor."""
    train = play.parse_setting(trained_on) if trained_on and method == "fixed" else None
    try:
        run = play.select_run(table, profile=ctx.profile, train=train, method=method or None,
                              seed=seed, store=ctx.store.root)  # fmt: skip
    except ValueError as e:
        if "not finished" not in str(e):
            raise
        return None, f"{e}; the reference controller plays instead"
    if not has_policy(run):
        return None, (f"run {run.name} keeps no saved actor in {ctx.profile}'s store; the "
                      "reference controller plays instead")  # fmt: skip
    return run, ""


def explore(
    ctx: ReportContext,
    table: str = "table1",
    trained_on: str = "mass=10",
    method: str = "fixed",
    seed: int = 0,
    test_physics: str = "",
    steps: int = 0,
    episode: int = 0,
    every: int = 1,
    width: int = 256,
) -> Exploration:
    """Play ``table``'s run (``method``; for ``fixed``, trained on ``trained_on``) with
    ``seed`` on ``test_physics`` (empty: its training setting) for ``steps`` steps (0: the
    longer T of :func:`long_T`) from the protocol's test start ``episode``, and run it from
    every test start for 300 steps and the longer T. Bad choices raise ``ValueError``."""
    from rgsc.controllers import make_controller

    specs = play.table_specs(table, ctx.profile)
    env_id = specs[0].env_id
    run, note = _choose(ctx, table, trained_on, method, seed)
    physics = play.check_physics(env_id, play.parse_setting(test_physics)) if test_physics else {}
    if not physics and method == "fixed" and trained_on:
        physics = play.check_physics(env_id, play.parse_setting(trained_on))
    policy = play.load_run(run)[0] if run is not None else make_controller(env_id, physics)
    if not 0 <= episode < N_EPISODES:
        raise ValueError(f"episode must be in 0..{N_EPISODES - 1}, got {episode!r}")
    Ts = tuple(sorted({ENVS[env_id][1], long_T(env_id)}))
    steps = int(steps) or Ts[-1]
    with torch_threads(1):  # small actors: one thread is fastest, and a busy core no trap
        rec = play.record(policy, env_id, physics, steps, eval_seeds(episode + 1)[episode],
                          every=every, width=width)  # fmt: skip
        ro = rollout(policy, env_id, [physics] * N_EPISODES, eval_seeds(N_EPISODES),
                     time_limit=Ts[-1])  # fmt: skip
    values = play.measure(env_id, ro.obs)
    ended = np.where(ro.terminated.any(axis=1), ro.terminated.argmax(axis=1) + 1, 0)
    what = f"{table}, " + (f"trained on {trained_on}" if method == "fixed" else method)
    choice = f"{what}, seed {seed} ({ctx.profile})"
    return Exploration(ctx, table, env_id, choice, run, note, rec, physics, Ts, values, ended,
                       episode, rec.fps)  # fmt: skip


def _live_frontend() -> bool:
    """True in a kernel a Jupyter server started for an open notebook (JupyterLab sets
    ``JPY_SESSION_NAME``); papermill and nbconvert, which cannot show widgets, do not."""
    return bool(os.environ.get("JPY_SESSION_NAME"))


def controls(ctx: ReportContext, table: str = "table1", **defaults: Any):
    """ipywidgets to pick the training setting, seed, test setting and steps, and play, when
    ipywidgets is installed and a live frontend shows them; else a line saying how to."""
    from IPython.display import Markdown

    try:
        import ipywidgets as w
    except ImportError:
        w = None
    if w is None or not _live_frontend():
        why = "ipywidgets is not installed" if w is None else "this page is not a live notebook"
        return Markdown(
            f"*Interactive controls appear when the notebook is open in JupyterLab ({why}); "
            "here, change the parameters cell (`trained_on`, `method`, `seed`, `test_physics`, "
            "`steps`, `episode`) and run it again, or use `rgsc play`.*"
        )
    from IPython.display import display

    specs = play.table_specs(table, ctx.profile)
    methods = sorted({play.method_of(s, table) for s in specs})
    fixed = sorted({play.train_setting(s) for s in specs if play.method_of(s, table) == "fixed"})
    keys = physics_keys(specs[0].env_id)
    tests = sorted({",".join(f"{k}={v:g}" for k, v in t.items()) for t in specs[0].test_settings})
    seeds = sorted({s.seed for s in specs})
    method = w.Dropdown(
        options=methods, value=defaults.get("method", methods[0]), description="method"
    )
    fixed = fixed or [""]
    trained = w.Dropdown(
        options=fixed, value=defaults.get("trained_on", fixed[0]), description="trained on"
    )
    seed = w.Dropdown(options=seeds, value=defaults.get("seed", seeds[0]), description="seed")
    test = w.Combobox(
        options=tests,
        value=defaults.get("test_physics", ""),
        placeholder=",".join(f"{k}=…" for k in keys),
        description="test on",
    )
    steps = w.IntSlider(value=defaults.get("steps", 0) or long_T(specs[0].env_id), min=20,
                        max=2000, step=20, description="steps")  # fmt: skip
    episode = w.IntSlider(value=defaults.get("episode", 0), min=0, max=N_EPISODES - 1,
                          description="start")  # fmt: skip
    button = w.Button(description="play", button_style="primary")
    out = w.Output()

    def run(_=None) -> None:
        out.clear_output(wait=True)
        with out:
            try:
                ex = explore(ctx, table, trained.value, method.value, seed.value, test.value,
                             steps.value, episode.value)  # fmt: skip
            except ValueError as e:
                print(f"error: {e}")
                return
            display(ex, ex.animation(), ex.figure())

    button.on_click(run)
    return w.VBox([w.HBox([method, trained, seed]), w.HBox([test, steps, episode]), button, out])
