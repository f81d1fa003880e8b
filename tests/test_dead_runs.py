"""Cart-pole's dead runs: the flag follows the declared rule, the tables drop exactly the
flagged runs, and every failed test episode is classified (on a fabricated smoke store)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import torch

from rgsc.agents import Actor, save_policy
from rgsc.experiments.plan import experiment_specs
from rgsc.experiments.store import RunStore
from rgsc.files import atomic_write_json, atomic_write_text
from rgsc.reporting import ReportContext
from rgsc.reporting.dead_runs import dead_runs
from tests.synthetic_store import _curve, _eval_rows


def _actor(push: float) -> Actor:
    """An actor that outputs ``tanh(push)`` on every state (|push| large: saturated)."""
    a = Actor(4, 1, [-1.0], [1.0], hidden_sizes=(8,))
    with torch.no_grad():
        for p in a.parameters():
            p.zero_()
        a.out.bias.fill_(push)
    return a


def _planted(spec) -> bool:
    """Half of the grid's runs are planted dead (short episodes, a saturated actor)."""
    return spec.method == "fixed" and int(spec.hash, 16) % 2 == 0


@pytest.fixture(scope="module")
def ctx(tmp_path_factory) -> ReportContext:
    root = tmp_path_factory.mktemp("dead")
    store = RunStore(root / "store")
    for spec in {s.hash: s for s in experiment_specs("table4", "smoke")}.values():
        rng = np.random.default_rng(int(spec.hash, 16) % 2**32)
        d = store.begin(spec)
        atomic_write_text(d / "eval.csv", pd.DataFrame(_eval_rows(spec, rng)).to_csv(index=False))
        curve = _curve(spec, rng, 0)
        if _planted(spec):
            curve["length"] = 12
        atomic_write_text(d / "curve.csv", curve.to_csv(index=False))
        atomic_write_json(d / "timings.json", {"env_steps": 100, "train_s": 1.0})
        save_policy(d / "policy", _actor(20.0 if _planted(spec) else 0.0))
        store.finish(spec)
    return ReportContext.create(
        "smoke", runs_dir=str(root / "store"), results_dir=str(root / "res"),
        figures_dir=str(root / "fig"),
    )  # fmt: skip


def test_the_flag_is_the_rule_and_the_tables_drop_exactly_the_flagged_runs(ctx):
    d = dead_runs(ctx)
    specs = {s.hash: s for s in experiment_specs("table4", "smoke")}
    assert set(d.runs["hash"]) == set(specs) and d.missing_actor == 0
    planted = {h for h, s in specs.items() if _planted(s)}
    assert 0 < len(planted) < len(specs)
    assert set(d.runs.loc[d.runs["dead"], "hash"]) == planted
    flagged = d.runs[d.runs["dead"]]
    assert (flagged["saturated_fraction"] == 1.0).all()
    assert (flagged["tail_median_length"] == 12).all()
    counts = d.counts().set_index(["table", "method"])
    assert counts.loc[("table7", "fixed"), "dead"] == len(planted)
    assert counts["runs"].sum() == len(specs)
    grid = d.grid()
    n_all = grid.xs("all", level="runs")["n_runs"].sum()
    n_live = grid.xs("without dead", level="runs")["n_runs"].sum()
    assert (n_all, n_live) == (counts.loc[("table7", "fixed"), "runs"], n_all - len(planted))
    assert set(d.methods().index.get_level_values("runs")) == {"all", "without dead"}


def test_every_test_episode_is_classified_by_how_it_ended(ctx):
    d = dead_runs(ctx)
    e = d.episodes
    assert set(e["end"]) <= {"survived", "track", "pole"}
    n_tests = len(experiment_specs("table4", "smoke")[0].test_settings)
    assert len(e) == len(d.runs) * n_tests * 6
    full_push = e[e["hash"].isin(d.runs.loc[d.runs["dead"], "hash"])]
    assert (full_push["end"] != "survived").all()  # a constant full push never lasts 500 steps
    assert (full_push["length"] < 500).all()
    row_sums = d.runs[["ends_survived", "ends_track", "ends_pole"]].sum(axis=1)
    np.testing.assert_allclose(row_sums, 1.0)
    check = d.check()  # fabricated eval.csv: the comparison runs, its values are made up
    assert len(check) == len(d.runs) * n_tests and check["match"].dtype == bool
    for path in d.save():
        assert path.is_file()


def test_runs_without_their_actor_are_counted_not_scored(tmp_path):
    store = RunStore(tmp_path / "store")
    spec = experiment_specs("table4", "smoke")[0]
    d = store.begin(spec)
    rng = np.random.default_rng(0)
    atomic_write_text(d / "eval.csv", pd.DataFrame(_eval_rows(spec, rng)).to_csv(index=False))
    atomic_write_text(d / "curve.csv", _curve(spec, rng, 0).to_csv(index=False))
    atomic_write_json(d / "timings.json", {"env_steps": 100})
    store.finish(spec)
    ctx = ReportContext.create(
        "smoke",
        runs_dir=str(tmp_path / "store"),
        results_dir=str(tmp_path / "res"),
        figures_dir=str(tmp_path / "f"),
    )
    result = dead_runs(ctx)
    assert result.missing_actor == 1 and result.runs.empty and result.counts().empty
