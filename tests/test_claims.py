"""The claims' rules on hand-made trials and on the paper's own tables (no store, no
training): degenerate data is never evidence, the paper's data passes every claim it makes,
and data that contradicts a claim fails it."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from rgsc.experiments.profiles import get_experiment
from rgsc.names import setting_label
from rgsc.reporting import claims
from rgsc.reporting.claims.curricula import _mean_tv_uniform
from rgsc.reporting.paper import load_paper_table
from rgsc.reporting.paper_trials import PaperTrials, error_trials, success_trials, trial_count


class Fake:
    """A trial source from dicts of trials × tests frames."""

    def __init__(self, grid=None, methods=None):
        self._grid, self._methods = grid or {}, methods or {}

    def grid(self, name):
        return self._grid.get(name, {})

    def methods(self, name):
        return self._methods.get(name, {})


def _tests(name: str) -> list[str]:
    return [setting_label(s) for s in get_experiment(name).test_settings]


def _grid(name: str, fill, n: int = 2) -> dict[str, pd.DataFrame]:
    """Every train row of ``name``: ``fill(train_label)`` -> (n, tests) values."""
    exp = get_experiment(name)
    return {
        setting_label(s): pd.DataFrame(fill(setting_label(s)), columns=_tests(name))
        for s in exp.train_settings
    } if n else {}  # fmt: skip


# -- degenerate data --------------------------------------------------------------------------
def test_a_grid_with_one_nonzero_cell_is_inconclusive():
    """Table 6 with one success in 50 cells (2 trials): ρ is defined at the data but not in
    the resamples that leave that trial out; those count as no trend, never dropped."""

    def fill(train):
        v = np.zeros((2, 10))
        if train == "mass=8":
            v[0, 0] = 1.0
        return v

    c = claims.trend_claim("1b", "t", "table6", "mass", Fake({"table6": _grid("table6", fill)}))
    assert c.ours == pytest.approx(0.354, abs=1e-3)
    assert c.verdict == claims.INCONCLUSIVE and c.ci_low == 0.0, c
    assert "undefined" in c.note


def test_an_oracle_that_never_succeeds_says_nothing():
    zero = {"table7": _grid("table7", lambda t: np.zeros((2, 12)))}
    rg = {"table4": {"rgsc": pd.DataFrame(np.zeros((2, 12)), columns=_tests("table4"))}}
    c = claims.oracle_claim("5b", "t", "table4", 0.04, Fake(zero, rg))
    assert c.ours == 0.0 and c.verdict == claims.INCONCLUSIVE and "never succeeds" in c.note


def test_no_variation_is_not_evidence_of_a_difference():
    tests = _tests("table4")
    same = {
        "table4": {m: pd.DataFrame(np.zeros((3, 12)), columns=tests) for m in ("rgsc", "joint")}
    }
    c = claims.compare_claim("6a", "t", "table4", "rgsc", "joint", Fake(methods=same))
    assert c.verdict == claims.INCONCLUSIVE


def test_heaviest_row_uses_exact_binomial_bounds():
    def source(k: int, n: int) -> Fake:
        def fill(train):
            v = np.ones((n, 10))
            v[k:, :4] = 0.0  # the last n - k trials fail test masses 1-4
            return v

        return Fake({"table1": _grid("table1", fill, n)})

    check = claims.heaviest_row_claim
    assert check("1c", "t", "table1", "mass", source(8, 8)).verdict == claims.SUPPORTED
    assert check("1c", "t", "table1", "mass", source(2, 2)).verdict == claims.INCONCLUSIVE
    assert check("1c", "t", "table1", "mass", source(0, 8)).verdict == claims.CONTRADICTED
    # fractional per-trial scores (the per-episode and independent-starts protocols) take a
    # bootstrap bound instead: a success rate of one half everywhere is no majority
    halves = Fake({"table1": _grid("table1", lambda t: np.full((2, 10), 0.5))})
    assert check("1c", "t", "table1", "mass", halves).verdict == claims.INCONCLUSIVE
    lows = Fake({"table1": _grid("table1", lambda t: np.full((8, 10), 0.2))})
    assert check("1c", "t", "table1", "mass", lows).verdict == claims.CONTRADICTED


def test_within_rule():
    assert claims.verdict_within(0.007, 0.0, 0.015, 14) == claims.SUPPORTED
    assert claims.verdict_within(0.05, 0.0, 0.015, 14) == claims.INCONCLUSIVE
    assert claims.verdict_within(0.3, 0.2, 0.015, 14) == claims.CONTRADICTED
    assert claims.verdict_within(0.0, 0.0, 0.015, 1) == claims.INSUFFICIENT


# -- the paper's own tables -------------------------------------------------------------------
def test_paper_trials_keep_the_printed_cells():
    assert trial_count(np.array([0.2, 0.6, 0.4, 0.0]), 6) == 5  # Table 7's fifths
    assert trial_count(np.array([0.75, 0.5, 1.0]), 6) == 4
    assert trial_count(np.array([0.93, 1.0]), 14) == 14
    assert trial_count(np.array([0.82, 0.83]), 6) == 6  # fits none: the stated count
    with pytest.raises(ValueError, match="1.5"):
        trial_count(np.array([1.5]), 6)
    for reading in (PaperTrials(), PaperTrials("nested")):
        off = []
        for name in ("table1", "table6", "table7"):
            printed = load_paper_table(name).frame.drop(columns="Avg")
            for train, frame in reading.grid(name).items():
                d = (frame.mean() - printed.loc[train]).abs()
                off += [(name, train, t) for t in d.index[d > 0.0051]]
        # the one printed rate no trial count fits: 0.82 read as 5/6
        assert off == [("table7", "cart_mass=5,pole_mass=0.1", "cart_mass=5,pole_mass=1")]
        t3 = reading.methods("table3")
        assert {k: len(v) for k, v in t3.items()} == {
            "joint": 14, "per": 14, "td": 13, "rgsc": 14, "rgsc_eta1": 14}  # fmt: skip
        assert t3["rgsc"].to_numpy().sum() == 14 * 10 - 1  # 13 of 14 at mass 10
    e = error_trials(pd.Series([0.2, 0.4]), 6, 0.1)
    assert np.allclose(e.mean(), [0.2, 0.4]) and np.allclose(e.std(ddof=0), [0.02, 0.04])
    s = success_trials(pd.Series([0.5, 0.5, 0.5, 0.5]), 4)
    assert list(s.sum(axis=1)) == [2, 2, 2, 2]  # failures dealt evenly
    assert list(success_trials(pd.Series([0.5, 0.5]), 4, "nested").sum(axis=1)) == [2, 2, 0, 0]


def test_the_papers_oracle_columns_are_its_grids_best_rows():
    """Tables 3–5 print the oracle: it is the best row of Tables 1, 7 and 2, which the claims
    re-derive from the grid."""
    for name, row in (("table3", "mass=10"), ("table4", "cart_mass=5,pole_mass=1"),
                      ("table5", "mass=2")):  # fmt: skip
        oracle = load_paper_table(name).frame["oracle"].drop(index="Avg")
        grid = load_paper_table(get_experiment(name).grid).frame
        assert np.allclose(grid.loc[row, oracle.index], oracle, atol=1e-9), name


def test_the_paper_passes_every_claim_it_makes():
    t = claims.paper_self_test()
    assert len(t) == 19
    assert (t["verdict"] == claims.SUPPORTED).all(), t.loc[t["verdict"] != claims.SUPPORTED]
    assert t.loc["5a", "ours"] == pytest.approx(1 / 140)  # 13 of 14 at one of 10 test masses
    assert t.loc["5c", "ours"] < 2.5 < t.loc["5d", "ours"] + 0.5


class Lowered:
    """The paper's trials with one column's trials replaced (a method made worse)."""

    def __init__(self, name: str, column: str, frame_fn):
        self.base, self.name, self.column, self.fn = PaperTrials(), name, column, frame_fn

    def grid(self, name):
        return self.base.grid(name)

    def methods(self, name):
        out = dict(self.base.methods(name))
        if name == self.name:
            out[self.column] = self.fn(out[self.column])
        return out


def test_the_self_test_flags_contradicting_data():
    """RGSC clearly below the oracle (failing masses 6–10 in every trial; ball-push error
    doubled): the closeness and comparison claims fail."""

    def fail_heavy(f):
        g = f.copy()
        g.loc[:, [f"mass={m}" for m in (6, 7, 8, 9, 10)]] = 0.0
        return g

    worse = Lowered("table3", "rgsc", fail_heavy)
    v = claims._frame(claims.table_claims(worse))["verdict"]
    assert v["5a"] == claims.CONTRADICTED and v["4a"] == claims.CONTRADICTED
    assert v["4b"] == claims.CONTRADICTED and v["4c"] == claims.CONTRADICTED
    v5 = claims._frame(claims.table_claims(Lowered("table5", "rgsc", lambda f: 3 * f)))
    assert v5.loc["5c", "verdict"] == claims.CONTRADICTED
    assert v5.loc["6b", "verdict"] == claims.CONTRADICTED


# -- compute -----------------------------------------------------------------------------------
def test_evaluation_lengths_follow_from_the_returns():
    """Cart-pole pays 1 per step alive, so a curriculum evaluation's return is its length;
    the other envs never end early."""
    from rgsc.rollout import rollout

    zero = lambda obs: np.zeros((obs.shape[0], 1))  # noqa: E731 - a policy that falls
    for env_id in ("rgsc/CartPoleContinuous-v0", "rgsc/Pendulum-v0"):
        ro = rollout(zero, env_id, [{}] * 3, [1, 2, 3])
        assert (claims.eval_episode_lengths(env_id, ro.returns) == ro.lengths).all(), env_id
    history = {"env_id": "rgsc/CartPoleContinuous-v0", "bandit_steps": [
        {"return_pre": [10.0, 12.0, 9.0], "return_post": [30.0, 31.0, 8.0]},
        {"return_pre": [5.0, 5.0, 5.0], "return_post": None}]}  # fmt: skip
    assert claims.curriculum_eval_steps(history) == 10 + 12 + 9 + 30 + 31 + 8 + 15
    pend = {
        "env_id": "rgsc/BallPush-v0",
        "bandit_steps": [{"return_pre": [-1.0] * 3, "return_post": [-2.0] * 3}] * 4,
    }
    assert claims.curriculum_eval_steps(pend) == 4 * 2 * 3 * 200


# -- curricula ---------------------------------------------------------------------------------
def test_the_no_preference_bandit_stays_near_uniform(tmp_path, monkeypatch):
    variables = (("mass", (2.0, 4.0, 6.0, 8.0, 10.0)),)
    params = (("beta", 0.05), ("eps", 0.05), ("eta", 0.03), ("importance", "joint"),
              ("multi", True))  # fmt: skip
    monkeypatch.setenv("RGSC_CACHE", str(tmp_path / "first"))
    null = claims.null_curricula.__wrapped__(variables, params, 20, runs=20)
    assert null.shape == (20, 20, 5) and np.allclose(null.sum(-1), 1.0)
    assert _mean_tv_uniform(null).max() < 0.2
    (saved,) = (tmp_path / "first").rglob("*.npy")  # what the next kernel reads
    assert np.load(saved).tobytes() == null.tobytes()
    monkeypatch.setenv("RGSC_CACHE", str(tmp_path / "second"))
    again = claims.null_curricula.__wrapped__(variables, params, 20, runs=20)
    assert np.array_equal(null, again)  # seeded: simulated again, the same bits


def test_each_table_notebook_gets_the_claims_read_off_its_table(tmp_path):
    """``claims_for`` gives a table's own claims, the rows ``check_claims`` has for it."""
    from rgsc.reporting import ReportContext
    from tests.synthetic_store import fabricate_store

    fabricate_store(tmp_path / "store", "smoke")
    ctx = ReportContext.create(
        "smoke", runs_dir=str(tmp_path / "store"), results_dir=str(tmp_path / "r"),
        figures_dir=str(tmp_path / "f"),
    )  # fmt: skip
    every = claims.check_claims(ctx)
    for name, ids in {"table1": ["1a", "1c"], "table2": ["3", "3b"], "fig1": ["8", "8b"]}.items():
        mine = claims.claims_for(name, ctx)
        assert list(mine.index) == ids, name
        pd.testing.assert_frame_equal(mine, every.loc[ids])
    t3 = claims.claims_for("table3", ctx)
    assert {"4a", "4d", "5a", "4a′", "5a′"} <= set(t3.index) and set(t3["source"]) == {"table3"}


def test_claims_on_an_unfinished_table_wait_in_every_output(tmp_path):
    """A run of Table 7 missing: its claims, and the compute claim reading it beside Table 4,
    are "waiting (n of N runs)" with no numbers, in ``check_claims`` (claims.csv) and in
    ``claims_for`` (the table's notebook); claims on finished tables keep their verdicts."""
    from rgsc.experiments.plan import experiment_specs
    from rgsc.reporting import ReportContext
    from tests.synthetic_store import fabricate_store

    store = fabricate_store(tmp_path / "store", "smoke")
    ctx = ReportContext.create(
        "smoke", runs_dir=str(tmp_path / "store"), results_dir=str(tmp_path / "r"),
        figures_dir=str(tmp_path / "f"),
    )  # fmt: skip
    before = claims.check_claims(ctx)
    assert not before["verdict"].str.startswith("waiting").any()
    specs = experiment_specs("table7", "smoke")
    (store.run_dir(specs[0]) / "DONE").unlink()
    ctx.store.refresh()  # a report context reads its store once
    after = claims.check_claims(ctx)
    n7, n4 = len(specs), len(experiment_specs("table4", "smoke"))
    waiting = after["verdict"].str.startswith("waiting")
    assert set(after.index[waiting]) == {"2a", "2b", "2c", "5b", "6a", "7b", "7e"}
    assert after.loc["2a", "verdict"] == f"waiting (table7: {n7 - 1} of {n7} runs)"
    # table4 holds table7's grid (its oracle), so it waits for the same run
    assert after.loc["7b", "verdict"] == (
        f"waiting (table4: {n4 - 1} of {n4} runs; table7: {n7 - 1} of {n7} runs)"
    )
    assert after.loc[waiting, ["ours", "ci_low", "ci_high"]].isna().all().all()
    assert (after.loc[waiting, "n_trials"] == 0).all() and (after.loc[waiting, "note"] == "").all()
    # the paper's own statistic stays (7b's: one policy instead of the grid's 12)
    keep = ["2a", "2b", "2c", "5b", "6a", "7b"]
    pd.testing.assert_series_equal(after.loc[keep, "paper"], before.loc[keep, "paper"])
    assert after.loc["7b", "paper"] == pytest.approx(1 / 12)
    pd.testing.assert_frame_equal(after.loc[~waiting], before.loc[~waiting])
    pd.testing.assert_frame_equal(claims.claims_for("table7", ctx), after.loc[["2a", "2b", "2c"]])
    # partial: the claims read the runs finished so far
    pd.testing.assert_frame_equal(claims.check_claims(ctx, partial=True).loc[~waiting],
                                  before.loc[~waiting])  # fmt: skip
    assert not claims.claims_for("table7", ctx, partial=True)["ours"].isna().all()
