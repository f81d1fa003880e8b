"""The pendulum tables re-scored under the declared protocols (rgsc.reporting.protocol_scoring
and rgsc.reporting.protocol_tables): the batched scoring equals rgsc.protocols.score, the
tables, comparisons, claims and figure from a fabricated smoke store and scores file, and
byte-stable outputs."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

import rgsc  # noqa: F401  (registers the envs)
from rgsc import protocols as pr
from rgsc.experiments.plan import experiment_specs
from rgsc.reporting import protocol_scoring as ps
from rgsc.reporting import protocol_tables as pt
from rgsc.reporting.context import ReportContext
from tests.synthetic_store import fabricate_store


def pd_policy(gain: float):
    def policy(obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        th, thd = np.arctan2(obs[:, 1], obs[:, 0]), obs[:, 2]
        return np.clip(-gain * th - 2 * thd, -2, 2).reshape(-1, 1).astype(np.float32)

    return policy


def test_stacked_batch_gives_each_policy_its_own_numbers():
    """Many actors in one long batch: each one's window maxima at every T of the grid equal
    rgsc.protocols.score's for it alone (printed and feasible_T)."""
    pols = [pd_policy(10.0), pd_policy(3.0)]
    masses = [1.0, 6.0]
    seeds = pr.PROTOCOLS["printed"].seeds()
    dev, grid = ps._window_maxima(pols, pr.GYM, masses, seeds, max(pr.T_GRID))
    assert grid == list(pr.T_GRID) and dev.shape == (2, len(grid), 2, len(seeds))
    for i, p in enumerate(pols):
        for name in ("printed", "feasible_T"):
            ref = pr.score(name, p, pr.GYM, masses)
            T = pr.PROTOCOLS[name].steps(pr.GYM)
            np.testing.assert_array_equal(dev[i, grid.index(T)], ref.max_deviation_deg[:, 0, :])


def test_partial_independent_runs_the_first_declared_draws():
    full = pr.PROTOCOLS["independent_starts"]
    part = ps.independent(pr.GYM, 10)
    assert part.n_draws == 10 and part.seeds(3) == full.seeds(3)[: 10 * pr.N_EPISODES]
    assert ps.independent(pr.GYM) is full
    assert ps.independent(pr.PYMUNK).n_draws == pr.ENGINE_DRAWS[pr.PYMUNK]


def _fake_scores(ctx: ReportContext, draws: int = 4) -> pd.DataFrame:
    """Scores of every finished run of the three tables and of the ceilings, made up: a run
    succeeds at test masses up to a limit that grows with T and with its train mass."""
    rng = np.random.default_rng(0)
    rows = []
    specs = {s.hash: s for n in ps.TABLES for s in ps.table_specs(ctx, n)}
    for h, s in sorted(specs.items()):
        masses = ps._masses(s)
        base = rng.integers(2, 6)
        for T in pr.T_GRID:
            reach = base + (T - 300) // 150
            for m in masses:
                ok = float(m <= reach)
                rows.append([s.env_id, h, s.seed, "T_grid", T, m, ok, 20.0 * (1 - ok), ""])
                if T == 300:
                    for p in ("printed", "per_episode"):
                        rows.append([s.env_id, h, s.seed, p, T, m, ok, 20.0 * (1 - ok), ""])
                if T == pr.FEASIBLE_T[s.env_id]:
                    rows.append([s.env_id, h, s.seed, "feasible_T", T, m, ok, 20 * (1 - ok), ""])
        for m in masses:
            bits = "".join(rng.choice(["0", "1"], size=draws))
            rows.append([s.env_id, h, s.seed, "independent_starts", 300, m,
                         bits.count("1") / draws, 10.0, bits])  # fmt: skip
    for env in (pr.GYM, pr.PYMUNK):
        masses = [float(m) for m in range(1, 11)]
        for T in pr.T_GRID:
            for m in masses:
                ok = float(m <= 5 + (T - 300) // 60)
                rows.append([env, "ceiling", -1, "T_grid", T, m, ok, 0.0, ""])
                if T == 300:
                    for p in ("printed", "per_episode"):
                        rows.append([env, "ceiling", -1, p, T, m, ok, 0.0, ""])
                if T == pr.FEASIBLE_T[env]:
                    rows.append([env, "ceiling", -1, "feasible_T", T, m, ok, 0.0, ""])
        for k in range(14):
            for m in masses:
                bits = "01" * (draws // 2)
                rows.append([env, "ceiling", k, "independent_starts", 300, m, 0.5, 0.0, bits])
    return ps._sorted(pd.DataFrame(rows, columns=ps.SCORE_COLUMNS))


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    root = tmp_path_factory.mktemp("protocols")
    fabricate_store(root / "runs", "smoke")
    ctx = ReportContext.create(
        "smoke", runs_dir=str(root / "runs"), results_dir=str(root / "res"),
        figures_dir=str(root / "fig"),
    )  # fmt: skip
    ps._save_scores(ctx, _fake_scores(ctx), pd.DataFrame([{"env_id": "x", "seconds": 1.0}]))
    first = pt.build(ctx)
    files = sorted(p for p in (root / "res").iterdir() if p.name.startswith("protocol"))
    figs = sorted((root / "fig").iterdir())
    snapshot = {p.name: p.read_bytes() for p in [*files, *figs]}
    pt.build(ctx)  # again, from the same records
    again = {p.name: p.read_bytes() for p in [*files, *figs]}
    return ctx, first, snapshot, again


def test_build_writes_every_output_byte_stable(built):
    ctx, out, snapshot, again = built
    expected = {
        "protocol_scores.csv.gz", "protocol_cost.csv", "protocol_printed_check.csv",
        "protocol_table1.csv", "protocol_table6.csv", "protocol_table3.csv",
        "protocol_table1_draws.csv", "protocol_comparisons.csv", "protocol_T.csv",
        "protocol_claims.csv", "protocol_T.png", "protocol_T.svg",
    }  # fmt: skip
    assert expected <= set(snapshot)
    assert snapshot == again
    meta = json.loads((ctx.results_dir / "protocol_scores.meta.json").read_text())
    assert meta["declaration"] == ps.fingerprint()


def test_tables_put_printed_first_with_the_protocols_ceiling(built):
    _, out, _, _ = built
    t1 = out["table1"]
    protocols = list(dict.fromkeys(t1.index.get_level_values("protocol")))
    assert protocols[0] == "printed" and "feasible_T" in protocols
    assert "ceiling" in t1.loc["printed"].index
    # the fake ceiling reaches masses 1-5 at T = 300, all ten at gym's T = 600
    assert t1.loc[("printed", "ceiling"), "mass=6"] == 0.0
    assert t1.loc[("feasible_T", "ceiling"), "mass=10"] == 1.0
    t3 = out["table3"]
    assert {"oracle (in-sample)", "oracle (cross-fitted)", "ceiling"} <= set(t3.columns)


def test_draws_summary_and_comparisons(built):
    _, out, _, _ = built
    d = out["table1_draws"]
    assert len(d) and (d["spread_low"] <= d["mean"]).all() and (d["mean"] <= d["spread_high"]).all()
    comp = out["comparisons"]
    assert set(comp["verdict"]) <= {pr.DIFFERENT, pr.EQUIVALENT, pr.INCONCLUSIVE, pr.INSUFFICIENT}
    printed = comp[comp["protocol"] == "printed"]
    assert printed["tests"].iloc[0].split() == [f"mass={m}" for m in range(1, 6)]


def test_claims_have_a_verdict_per_protocol(built):
    _, out, _, _ = built
    wide = out["claims"]
    assert {"verdict printed", "verdict feasible_T", "verdict independent_starts"} <= set(wide)
    assert "1a" in wide.index and "where the ceiling is above 0" in wide.loc["1a", "note printed"]


def test_the_curves_cover_the_T_grid(built):
    _, out, _, _ = built
    c = out["curves"]
    assert set(c["T"]) == set(pr.T_GRID) and "ceiling" in set(c["line"])


def test_a_changed_declaration_is_not_reused(built, monkeypatch):
    ctx = built[0]
    assert ps._load_cached(ctx)[0] is not None
    monkeypatch.setattr(ps, "fingerprint", lambda: "other")
    assert ps._load_cached(ctx)[0] is None


@pytest.mark.slow
def test_printed_reproduces_a_committed_paper_run():
    """One saved paper actor per engine, re-scored: every success as in its eval.csv."""
    from rgsc.agents import load_policy
    from rgsc.experiments import RunStore
    from rgsc.paths import committed_runs

    store = RunStore(committed_runs("paper"))
    for name in ("table1", "table6"):
        spec = next(s for s in experiment_specs(name, "paper") if store.is_done(s, warn=False))
        pol = load_policy(store.run_dir(spec))
        got = pr.score("printed", pol, spec.env_id)
        ev = store.load_eval(spec)
        ev = ev[ev["metric"] == "success"]
        assert [got.score[float(m)] for m in ev["test_mass"]] == list(ev["value"])


def test_rescoring_independent_starts_drops_only_that_engines_old_cost():
    cost = pd.DataFrame({
        "env_id": [pr.GYM, pr.GYM, pr.GYM, pr.PYMUNK],
        "part": ["shared starts, T grid", "independent starts (10 draws)",
                 "ceiling, independent starts (10 draws)", "independent starts (10 draws)"],
    })  # fmt: skip
    kept = ps._without_independent_cost(cost, pr.GYM)
    assert kept.values.tolist() == [
        [pr.GYM, "shared starts, T grid"], [pr.PYMUNK, "independent starts (10 draws)"]
    ]  # fmt: skip
    assert ps._without_independent_cost(pd.DataFrame(), pr.GYM).empty
