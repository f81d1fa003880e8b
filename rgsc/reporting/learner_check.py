"""The learner check (notebook ``13_learner_check``): is it DDPG, or rgsc's DDPG, that leaves
so many cart-pole runs saturated and unlearnt?

Three arms (:data:`rgsc.experiments.profiles.LEARNER_ARMS`) on two training settings, six
seeds each at the paper profile's budget: rgsc's DDPG as in Table 7 (the same records),
Stable-Baselines3's DDPG with the same settings, and rgsc's DDPG with Gaussian exploration
noise. Per run, from its record and its saved actor, with no training:

* ``dead``: the dead-run rule declared in :mod:`rgsc.protocols` (training curve and actor,
  never test success);
* ``success``: test success on Table 7's 12 test settings (the printed protocol, as stored
  in ``eval.csv``), averaged over the settings;
* ``ends_track`` / ``ends_pole`` / ``survived``: how the final actor's test episodes end
  (the cart leaving the track, the pole falling, or neither in 500 steps), re-rolled in one
  batch on the protocol's own starts;
* ``late_pass``: the fraction of the second half's checkpoints at which the policy passes
  its own training setting (does success hold once reached?);
* ``env_steps`` and ``cpu_s``: what the run cost (its process's CPU seconds, which other
  work on the machine does not inflate as it does wall time).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from rgsc.evaluation import CARTPOLE_STEPS, N_EPISODES, eval_seeds
from rgsc.experiments.plan import learner_check_specs
from rgsc.experiments.profiles import (
    LEARNER_ARMS,
    LEARNER_CHECK_ENV,
    LEARNER_CHECK_SETTINGS,
    learner_arm_of,
)
from rgsc.experiments.results import bootstrap_ci
from rgsc.experiments.spec import RunSpec
from rgsc.names import setting_label
from rgsc.reporting.context import ReportContext

NAME = "learner_check"
ARM_TITLES = {a.name: a.title for a in LEARNER_ARMS}

# The reading of the dead-run counts, declared in docs/decisions.md ("Learner check"): per
# training setting, once both arms have all their seeds, one-sided Fisher exact tests on the
# dead counts at this level.
ALPHA = 0.05
COMPARISONS = (("rgsc_ou", "sb3_ou"), ("rgsc_ou", "rgsc_gaussian"))
"""(base, other) pairs read per training setting: rgsc's DDPG against the peer, and against
Gaussian exploration noise."""


@lru_cache(maxsize=1024)
def fisher_more_dead(dead_a: int, runs_a: int, dead_b: int, runs_b: int) -> float:
    """One-sided Fisher exact p-value that arm a's runs die more often than arm b's."""
    from scipy.stats import fisher_exact

    table = [[dead_a, runs_a - dead_a], [dead_b, runs_b - dead_b]]
    return float(fisher_exact(table, alternative="greater").pvalue)


def reading(runs: pd.DataFrame) -> pd.DataFrame:
    """Per training setting and comparison (:data:`COMPARISONS`): the dead counts of both
    arms over their finished runs, the one-sided p-values both ways, and the outcome:

    * ``"base dies more"``: the base arm (rgsc_ou) dies more often, p < :data:`ALPHA`;
    * ``"other dies more"``: the other arm dies more often, p < :data:`ALPHA`;
    * ``"as often"``: neither, and the other arm has at least as many dead runs;
    * ``"fewer, not significant"``: neither, and the other arm has fewer dead runs;
    * ``"not yet"``: an arm has unfinished runs (or runs kept without their actor).

    ``settled``: the comparison's verdict (:func:`verdicts`) where every way its unfinished
    runs could end (each dead or not) gives the same one, else empty. The rule is the same;
    this only says when the runs still to come can no longer change what it will read.
    """
    trains = list(dict.fromkeys(runs["train"]))
    rows = [_row(t, b, o, _counts(runs, b, t), _counts(runs, o, t))
            for t in trains for b, o in COMPARISONS]  # fmt: skip
    cols = ["train", "base", "other", "base_dead", "base_runs", "other_dead", "other_runs",
            "p_base_more", "p_other_more", "outcome", "settled"]  # fmt: skip
    out = pd.DataFrame(rows, columns=cols[:-1])
    out["settled"] = out["other"].map(_settled(runs, trains))
    return out.reindex(columns=cols)


def _counts(runs: pd.DataFrame, arm: str, train: str) -> tuple[int, int, int]:
    """An arm's (dead, known, total) runs on a training setting: known ones are finished with
    their actor read."""
    g = runs[(runs["arm"] == arm) & (runs["train"] == train)]
    known = g[g["done"]]["dead"].dropna()
    return int(known.astype(bool).sum()), len(known), len(g)


def _row(train: str, base: str, other: str, cb: tuple, co: tuple) -> dict[str, Any]:
    (db, nb, tb), (do, no, to) = cb, co
    row: dict[str, Any] = {"train": train, "base": base, "other": other, "base_dead": db,
                           "base_runs": nb, "other_dead": do, "other_runs": no}  # fmt: skip
    if nb < tb or no < to or not (nb and no):
        return row | {"p_base_more": np.nan, "p_other_more": np.nan, "outcome": "not yet"}
    p_base, p_other = fisher_more_dead(db, nb, do, no), fisher_more_dead(do, no, db, nb)
    if p_base < ALPHA:
        outcome = "base dies more"
    elif p_other < ALPHA:
        outcome = "other dies more"
    else:
        outcome = "as often" if do / no >= db / nb else "fewer, not significant"
    return row | {"p_base_more": p_base, "p_other_more": p_other, "outcome": outcome}


def _settled(runs: pd.DataFrame, trains: list[str]) -> dict[str, str]:
    """Per comparison: the verdict every completion of its unfinished runs gives, or ""."""
    out = {other: "" for _, other in COMPARISONS}
    for base, other in COMPARISONS if trains else ():
        ways = []  # per setting: every (base, other) count its runs may end with
        for t in trains:
            (db, nb, tb), (do, no, to) = _counts(runs, base, t), _counts(runs, other, t)
            ways.append([(t, (db + i, tb, tb), (do + j, to, to))
                         for i in range(tb - nb + 1) for j in range(to - no + 1)])  # fmt: skip
        said = {
            verdicts(pd.DataFrame([_row(t, base, other, cb, co) for t, cb, co in way]))[other]
            for way in itertools.product(*ways)
        }
        out[other] = said.pop() if len(said) == 1 and "not yet" not in said else ""
    return out


def episode_ends(policy: Any, test_settings: list[dict[str, float]]) -> dict[str, float]:
    """How the protocol's test episodes end: fractions ``survived``, ``ends_track`` (the cart
    left the track) and ``ends_pole`` (the pole fell), over every setting × start."""
    from rgsc.protocols import cartpole_episode_ends
    from rgsc.rollout import rollout

    physics = [dict(s) for s in test_settings for _ in range(N_EPISODES)]
    seeds = eval_seeds(N_EPISODES) * len(test_settings)
    ro = rollout(policy, LEARNER_CHECK_ENV, physics, seeds, max_steps=CARTPOLE_STEPS)
    end = cartpole_episode_ends(ro.lengths, ro.obs)
    return {
        "survived": float((end == "survived").mean()),
        "ends_track": float((end == "track").mean()),
        "ends_pole": float((end == "pole").mean()),
    }


def run_row(spec: RunSpec, store) -> dict[str, Any]:
    """One finished run's row (see the module docstring). A run kept without its actor
    (trained without ``--save-weights``) has no ``dead``, ``saturated_fraction`` or
    episode ends: those are read from the actor."""
    from rgsc.agents import has_policy, load_policy
    from rgsc.protocols import dead_run, saturated_fraction, tail_median_length

    curve = store.load_curve(spec)
    lengths = curve["length"].to_numpy()
    ev = store.load_eval(spec)
    success = ev[ev["metric"] == "success"]
    own = setting_label({k: v[0] for k, v in spec.variables})
    row: dict[str, Any] = {
        "tail_median_length": tail_median_length(lengths),
        "success": float(success["value"].mean()),
        "own_success": float(success.loc[success["test"] == own, "value"].mean()),
    }
    if has_policy(store.run_dir(spec)):
        policy = load_policy(store.run_dir(spec))
        saturated = saturated_fraction(policy)
        row.update(dead=dead_run(lengths, saturated), saturated_fraction=saturated,
                   **episode_ends(policy, spec.test_settings))  # fmt: skip
    timings = store.load_json(spec, "timings.json")
    row["env_steps"] = int(timings["env_steps"])
    row["cpu_s"] = float(timings.get("cpu_s", float("nan")))  # what a rerun would cost
    if store.has(spec, "checkpoints.csv"):
        ck = store.load_csv(spec, "checkpoints.csv")
        ck = ck[(ck["metric"] == "success") & (ck["test"] == own)]
        budget = spec.budget_steps or ck["env_step"].max()
        late = ck[ck["env_step"] > budget / 2]
        row["late_pass"] = float(late["value"].mean()) if len(late) else float("nan")
    return row


def _count(flags: pd.Series) -> float:
    """True flags among the known ones (runs kept without their actor have none): NaN if none
    is known."""
    known = flags.dropna()
    return int(known.astype(bool).sum()) if len(known) else np.nan


@dataclass
class LearnerCheck:
    """The learner check's runs of one profile: a row per run, and the summaries."""

    ctx: ReportContext
    runs: pd.DataFrame

    @property
    def done(self) -> int:
        return int(self.runs["done"].sum())

    @property
    def total(self) -> int:
        return len(self.runs)

    def summary(self) -> pd.DataFrame:
        """Per arm and training setting: runs done of total, dead runs, test success with a
        bootstrap 95% interval over seeds, how test episodes end, and late checkpoints."""
        rows = []
        cols = ["arm", "train", "runs", "dead", "success", "ci_low", "ci_high", "survived",
                "ends_track", "ends_pole", "late_pass"]  # fmt: skip
        for (arm, train), g in self.runs.groupby(["arm", "train"], sort=False):
            d = g[g["done"]]
            mean, lo, hi = bootstrap_ci(d["success"].to_numpy()) if len(d) else (np.nan,) * 3
            rows.append({
                "arm": arm, "train": train, "runs": f"{len(d)} of {len(g)}",
                "dead": _count(d["dead"]),
                "success": mean, "ci_low": lo, "ci_high": hi,
                **{k: d[k].mean() if len(d) else np.nan
                   for k in ("survived", "ends_track", "ends_pole", "late_pass")},
            })  # fmt: skip
        return pd.DataFrame(rows, columns=cols)

    def reading(self) -> pd.DataFrame:
        """The declared reading of the dead-run counts (:func:`reading`)."""
        return reading(self.runs)

    def save(self) -> list[Path]:
        runs = self.runs.copy()
        return [
            self.ctx.save_table(self.summary(), NAME, index=False, float_format="%.4f"),
            self.ctx.save_table(runs, f"{NAME}_runs", index=False, float_format="%.4f"),
            self.ctx.save_table(
                self.reading(), f"{NAME}_reading", index=False, float_format="%.4f"
            ),  # fmt: skip
        ]

    def figure(self):
        """Test success with its interval, and dead runs of the finished runs, per arm."""
        import matplotlib.pyplot as plt

        from rgsc.reporting import figures

        s = self.summary()
        if s.empty:  # a profile with no learner check (quick)
            message = f"profile {self.ctx.profile} has no learner-check runs"
            return figures._empty(self.ctx, NAME, "Learner check", message)
        trains = list(dict.fromkeys(s["train"]))
        arms = list(dict.fromkeys(s["arm"]))
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
        width = 0.8 / max(1, len(arms))
        x = np.arange(len(trains))
        for i, arm in enumerate(arms):
            sub = s[s["arm"] == arm].set_index("train").reindex(trains)
            pos = x + (i - (len(arms) - 1) / 2) * width
            err = np.vstack([sub["success"] - sub["ci_low"], sub["ci_high"] - sub["success"]])
            ax1.bar(pos, sub["success"], width, yerr=np.nan_to_num(err), capsize=3,
                    label=ARM_TITLES.get(arm, arm))  # fmt: skip
            ax2.bar(pos, sub["dead"], width, label=ARM_TITLES.get(arm, arm))
            for p, n in zip(pos, sub["runs"], strict=True):
                ax2.annotate(str(n).replace(" of ", "/"), (p, 0), ha="center", va="bottom",
                             fontsize=7, xytext=(0, 2), textcoords="offset points")  # fmt: skip
        for ax in (ax1, ax2):
            ax.set_xticks(x, [t.replace(",", ", ").replace("_mass", "") for t in trains])
            ax.set_xlabel("training setting")
        ax1.set_ylim(0, 1)
        ax1.set_ylabel("test success (12 settings), mean over seeds")
        ax1.set_title("success, 95% interval over seeds")
        ax2.set_ylabel("dead runs (finished runs shown as done/total)")
        ax2.set_title("dead runs (rgsc.protocols.dead_run)")
        ax2.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1))
        fig.tight_layout()
        figures.save_figure(fig, self.ctx, NAME)
        return fig


def verdicts(read: pd.DataFrame) -> dict[str, str]:
    """What the reading says, by the rule declared in ``docs/decisions.md``, per comparison:

    * ``sb3_ou``: ``"only rgsc's DDPG dies"`` when rgsc_ou dies more often on some setting and
      the peer more often on none; ``"DDPG dies on this task"`` when on every setting the peer
      dies as often or more; else ``"inconclusive"``;
    * ``rgsc_gaussian``: ``"removes the dead runs"`` when no Gaussian run is dead;
      ``"fewer dead runs"`` when rgsc_ou dies more often on some setting; else ``"does not
      remove the dead runs"``;

    ``"not yet"`` while a setting of the comparison is unfinished.
    """
    out = {}
    for other, g in read.groupby("other", sort=False):
        outcomes = set(g["outcome"])
        if "not yet" in outcomes:
            out[other] = "not yet"
        elif other == "sb3_ou":
            if "base dies more" in outcomes and "other dies more" not in outcomes:
                out[other] = "only rgsc's DDPG dies"
            elif outcomes <= {"as often", "other dies more"}:
                out[other] = "DDPG dies on this task"
            else:
                out[other] = "inconclusive"
        elif (g["other_dead"] == 0).all():
            out[other] = "removes the dead runs"
        elif "base dies more" in outcomes:
            out[other] = "fewer dead runs"
        else:
            out[other] = "does not remove the dead runs"
    return out


def final_fails(runs: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``runs``' live runs (finished, not dead), and those of them whose final actor fails
    its own training setting. A run kept without its actor has no dead flag (NaN): it is
    neither alive nor dead here."""
    alive = runs[runs["done"].astype(bool) & runs["dead"].eq(False)]
    return alive, alive[alive["own_success"] == 0]


def learner_check(ctx: ReportContext) -> LearnerCheck:
    """The profile's learner-check runs from its store (finished ones scored, others listed)."""
    from rgsc.agents.policy import torch_threads  # here: the summary reads the verdicts alone

    rows = []
    finished = ctx.store.done_hashes()
    for spec in learner_check_specs(ctx.profile):
        done = spec.hash in finished
        row = {"arm": learner_arm_of(spec), "train": spec.train_label, "seed": spec.seed,
               "hash": spec.hash, "done": done}  # fmt: skip
        if done:
            with torch_threads(1):
                row.update(run_row(spec, ctx.store))
        rows.append(row)
    cols = ["arm", "train", "seed", "hash", "done", "dead", "tail_median_length",
            "saturated_fraction", "success", "own_success", "survived", "ends_track",
            "ends_pole", "late_pass", "env_steps", "cpu_s"]  # fmt: skip
    frame = pd.DataFrame(rows).reindex(columns=cols)
    frame["done"] = frame["done"].astype(bool)
    return LearnerCheck(ctx, frame)


__all__ = [
    "ALPHA",
    "LEARNER_CHECK_SETTINGS",
    "LearnerCheck",
    "episode_ends",
    "final_fails",
    "fisher_more_dead",
    "learner_check",
    "reading",
    "run_row",
    "verdicts",
]
