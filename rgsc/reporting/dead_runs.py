"""Cart-pole's dead runs and failed test episodes (Tables 7 and 4), from the saved actors.

A run is *dead* by :func:`rgsc.protocols.dead_run`: its training episodes stay short to the
end and its actor sits at the action bound on nearly every state. The flag reads the
training curve and the actor only, never test success, and the same rule holds for every
method. Each finished run's final actor is rolled out again on the printed protocol (its
test settings, the shared starts, 500 steps) in one batch, and every failed test episode is
classified by how it ended: the cart left the track (``|x| > 2.4``) or the pole fell, and
at which step. The re-rolled success must equal the run's committed ``eval.csv`` cell by
cell (:attr:`DeadRuns.check`).

Tables 7 and 4 are then shown with every run and without the dead ones, labelled; Table 4's
oracle row is chosen on the grid's own runs in each version (the best row average).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pandas as pd

from rgsc import protocols as pr
from rgsc.agents.policy import has_policy, load_policy, torch_threads
from rgsc.evaluation import CARTPOLE_STEPS, N_EPISODES, eval_seeds
from rgsc.experiments.plan import experiment_specs
from rgsc.experiments.profiles import column_of, get_experiment
from rgsc.experiments.results import collect, grid_table, method_table
from rgsc.experiments.spec import RunSpec
from rgsc.names import setting_label
from rgsc.reporting.context import ReportContext
from rgsc.rollout import StackedPolicy, rollout

NAME = "dead_runs"
GRID, METHODS = "table7", "table4"
#: Policies re-rolled per batch (each has 12 settings × 6 starts): bounds memory, not numbers.
POLICIES_PER_BATCH = 40
ENDS = ("survived", "track", "pole")
EPISODE_COLUMNS = ["hash", "test", "start", "end", "length"]
RUN_COLUMNS = [
    "hash", "table", "method", "train", "seed", "tail_median_length", "saturated_fraction",
    "dead", *(f"ends_{k}" for k in ENDS), "median_fail_step",
]  # fmt: skip


def _finished(ctx: ReportContext) -> list[RunSpec]:
    """Table 4's finished runs (its grid's, Table 7's, among them), each once."""
    done = ctx.store.done_hashes()
    specs = {s.hash: s for s in experiment_specs(METHODS, ctx.profile) if s.hash in done}
    return list(specs.values())


def _episodes(specs: list[RunSpec], ctx: ReportContext) -> pd.DataFrame:
    """One row per (run, test setting, start): how the episode ended and its length."""
    rows = []
    for i in range(0, len(specs), POLICIES_PER_BATCH):
        chunk = specs[i : i + POLICIES_PER_BATCH]
        policies = [load_policy(ctx.store.run_dir(s)) for s in chunk]
        physics, seeds, owners = [], [], []
        for s in chunk:
            for t in s.test_settings:
                physics += [dict(t)] * N_EPISODES
                seeds += eval_seeds(N_EPISODES)
                owners += [(s.hash, setting_label(dict(t)), j) for j in range(N_EPISODES)]
        rows_each = [len(s.test_settings) * N_EPISODES for s in chunk]
        ro = rollout(StackedPolicy(policies, rows_each), pr.CARTPOLE, physics, seeds,
                     max_steps=CARTPOLE_STEPS)  # fmt: skip
        end = pr.cartpole_episode_ends(ro.lengths, ro.obs)
        for (h, test, j), e, n in zip(owners, end, ro.lengths, strict=True):
            rows.append((h, test, j, str(e), int(n)))
    return pd.DataFrame(rows, columns=EPISODE_COLUMNS)


def _runs(specs: list[RunSpec], ctx: ReportContext, episodes: pd.DataFrame) -> pd.DataFrame:
    grid = {s.hash for s in experiment_specs(GRID, ctx.profile)}
    by_run = episodes.groupby("hash")
    rows = []
    for s in specs:
        lengths = ctx.store.load_curve(s)["length"].to_numpy()
        saturated = pr.saturated_fraction(load_policy(ctx.store.run_dir(s)))
        e = by_run.get_group(s.hash)
        failed = e[e["end"] != "survived"]
        rows.append({
            "hash": s.hash, "table": GRID if s.hash in grid else METHODS,
            "method": "fixed" if s.hash in grid else column_of(s), "train": s.train_label,
            "seed": s.seed, "tail_median_length": pr.tail_median_length(lengths),
            "saturated_fraction": saturated, "dead": pr.dead_run(lengths, saturated),
            **{f"ends_{k}": float((e["end"] == k).mean()) for k in ENDS},
            "median_fail_step": float(failed["length"].median()) if len(failed) else np.nan,
        })  # fmt: skip
    return pd.DataFrame(rows, columns=RUN_COLUMNS)


@dataclass
class DeadRuns:
    """Cart-pole's finished runs with their dead-run flags and test-episode ends."""

    ctx: ReportContext
    runs: pd.DataFrame
    """One row per run: its table (``table7`` for the grid's runs, else ``table4``), method,
    training setting, seed, the dead-run rule's two inputs and verdict, and the fractions of
    its test episodes that survived, left the track or dropped the pole."""
    episodes: pd.DataFrame
    """One row per test episode: ``end`` (survived, track, pole) and ``length`` (steps)."""
    missing_actor: int
    """Finished runs kept without their actor (not scored here)."""

    def counts(self) -> pd.DataFrame:
        """Dead runs per table and method (Table 4's oracle is a grid row: its runs are
        Table 7's, counted there)."""
        g = self.runs.groupby(["table", "method"], sort=False)
        out = g.agg(runs=("dead", "size"), dead=("dead", "sum")).reset_index()
        out["dead"] = out["dead"].astype(int)
        return out

    def failures(self) -> pd.DataFrame:
        """Per table and method: how the test episodes ended, and the median failure step."""
        e = self.episodes.merge(self.runs[["hash", "table", "method", "dead"]], on="hash")
        rows = []
        for (table, method), g in e.groupby(["table", "method"], sort=False):
            failed = g[g["end"] != "survived"]
            rows.append({
                "table": table, "method": method, "episodes": len(g),
                **{k: float((g["end"] == k).mean()) for k in ENDS},
                "median_fail_step": float(failed["length"].median()) if len(failed) else np.nan,
                "track_of_live_failures": float(
                    (failed.loc[~failed["dead"], "end"] == "track").mean()
                ) if (~failed["dead"]).any() else np.nan,
            })  # fmt: skip
        return pd.DataFrame(rows)

    def check(self) -> pd.DataFrame:
        """The re-rolled success (all 6 starts survive) against each run's committed
        ``eval.csv``, per run and test setting; ``match`` must be True everywhere."""
        ok = self.episodes.assign(s=self.episodes["end"] == "survived")
        mine = ok.groupby(["hash", "test"])["s"].all().astype(float).rename("rerolled")
        df = self._collected[0]
        df = df[df["metric"] == "success"].drop_duplicates(["hash", "test"])
        theirs = df.set_index(["hash", "test"])["value"].rename("eval_csv")
        out = pd.concat([mine, theirs], axis=1, join="inner").reset_index()
        out["match"] = out["rerolled"] == out["eval_csv"]
        return out

    def _versions(self) -> list[tuple[str, bool]]:
        """``all``, and ``without dead`` where any run could be flagged (a profile that kept
        no actor, quick, has only the first)."""
        return [("all", False)] + ([("without dead", True)] if len(self.runs) else [])

    @cached_property
    def _collected(self) -> tuple[pd.DataFrame, pd.DataFrame]:
        """Table 4's and Table 7's evaluation rows, read once for every version and table."""
        return (
            collect(METHODS, self.ctx.profile, self.ctx.store),
            collect(GRID, self.ctx.profile, self.ctx.store),
        )

    def _eval(self, live: bool) -> tuple[pd.DataFrame, pd.DataFrame]:
        df, grid_df = self._collected
        if live:
            dead = set(self.runs.loc[self.runs["dead"], "hash"])
            df, grid_df = df[~df["hash"].isin(dead)], grid_df[~grid_df["hash"].isin(dead)]
        return df, grid_df

    def grid(self) -> pd.DataFrame:
        """Table 7 (train × test success) with every run and without the dead ones: a
        ``runs`` column (``all`` / ``without dead``) and the live runs' count per row."""
        parts = []
        for label, live in self._versions():
            _, grid_df = self._eval(live)
            t = grid_table(grid_df, get_experiment(GRID))
            n = grid_df.drop_duplicates("hash").groupby("train")["hash"].size()
            t.insert(0, "n_runs", n.reindex(t.index).fillna(0).astype(int))
            parts.append(t.assign(runs=label).set_index("runs", append=True))
        return pd.concat(parts).reorder_levels(["runs", "train"])

    def methods(self) -> pd.DataFrame:
        """Table 4 (test × method success) with every run and without the dead ones."""
        parts = []
        for label, live in self._versions():
            df, grid_df = self._eval(live)
            t = method_table(df, get_experiment(METHODS), grid_df)
            parts.append(t.assign(runs=label).set_index("runs", append=True))
        return pd.concat(parts).reorder_levels(["runs", "test"])

    def save(self) -> list:
        t = dict(index=False, float_format="%.4f")
        return [
            self.ctx.save_table(self.runs, f"{NAME}_runs", **t),
            self.ctx.save_table(self.counts(), NAME, **t),
            self.ctx.save_table(self.failures(), f"{NAME}_failures", **t),
            self.ctx.save_table(self.grid(), f"{NAME}_table7", float_format="%.4f"),
            self.ctx.save_table(self.methods(), f"{NAME}_table4", float_format="%.4f"),
        ]


def dead_runs(ctx: ReportContext) -> DeadRuns:
    """Flag and re-roll every finished cart-pole run of Tables 7 and 4 that kept its actor."""
    specs = _finished(ctx)
    kept = [s for s in specs if has_policy(ctx.store.run_dir(s))]
    episodes, runs = pd.DataFrame(columns=EPISODE_COLUMNS), pd.DataFrame(columns=RUN_COLUMNS)
    if kept:
        with torch_threads(1):
            episodes = _episodes(kept, ctx)
            runs = _runs(kept, ctx, episodes)
    runs["dead"] = runs["dead"].astype(bool)
    return DeadRuns(ctx, runs, episodes, len(specs) - len(kept))


__all__ = ["DeadRuns", "dead_runs"]
