"""Reporting without training or kernels: the paper's tables, our tables, claims and figures
on a fabricated store (plumbing only: the values are made up with a known structure)."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os

import numpy as np
import pandas as pd
import pytest

from rgsc.envs import ENVS
from rgsc.experiments import EXPERIMENTS, experiment_specs
from rgsc.experiments.plan import budget_specs
from rgsc.experiments.profiles import PROFILES, VARIANTS, column_of
from rgsc.experiments.store import RunStore
from rgsc.names import setting_label
from rgsc.reporting import (
    ReportContext,
    claims,
    curriculum_figures,
    figures,
    random_ceiling,
    results_claims,
    results_page,
    results_tables,
    tables,
)
from rgsc.reporting.claims.statistics import _spearman
from rgsc.reporting.labels import CEILING, CEILING_MET, CEILING_OPEN, CEILING_ROWS, METHOD_NAMES
from rgsc.reporting.paper import PAPER_TABLE_NAMES, load_paper_table, paper_tables
from tests.synthetic_store import (
    fabricate_fixed_ceiling,
    fabricate_start_scores,
    fabricate_store,
)

SYNTH = "synthetic-test"


@pytest.fixture(scope="module")
def ctx(tmp_path_factory):
    """A 3-trial profile over a fabricated store (module-scoped: fabricated once)."""
    mp = pytest.MonkeyPatch()
    smoke = PROFILES["smoke"]
    trials = {
        k: (3 if isinstance(v, int) else dict.fromkeys(v, 3)) for k, v in smoke.trials.items()
    }
    mp.setitem(PROFILES, SYNTH, dataclasses.replace(smoke, name=SYNTH, trials=trials))
    # the random-start ceiling's physics (minutes) is tested in test_random_starts.py
    mp.setattr(random_ceiling, "_compute", fabricate_start_scores)
    mp.setattr(random_ceiling, "_fixed", fabricate_fixed_ceiling)
    root = tmp_path_factory.mktemp("reporting")
    fabricate_store(root / "store", SYNTH)
    c = ReportContext.create(
        SYNTH,
        runs_dir=str(root / "store"),
        results_dir=str(root / "res"),
        figures_dir=str(root / "fig"),
    )
    yield c
    mp.undo()


# -- the paper's tables --------------------------------------------------------------------
def test_paper_tables_align_with_the_experiments():
    for name in PAPER_TABLE_NAMES:
        t = load_paper_table(name)
        exp = EXPERIMENTS[name]
        assert t.caption.startswith(f"Table {name[-1]}:"), t.caption
        assert t.metric == exp.metric and t.kind == exp.kind
        tests = [setting_label(s) for s in exp.test_settings]
        if t.kind == "grid":
            assert list(t.frame.index) == [setting_label(s) for s in exp.train_settings]
            assert list(t.frame.columns) == [*tests, "Avg"]
            avg = t.frame.drop(columns="Avg").mean(axis=1)
            assert np.allclose(avg, t.frame["Avg"], atol=0.015), name  # printed, rounded
        else:
            assert sorted(t.frame.index[:-1]) == sorted(tests) and t.frame.index[-1] == "Avg"
            # variants (RGSC with η = 1) are ours: the paper prints one RGSC column
            assert list(t.frame.columns) == [
                "oracle",
                *(m for m in exp.methods if m not in VARIANTS),
            ]
            assert np.allclose(t.frame.iloc[:-1].mean(), t.frame.loc["Avg"], atol=0.01), name


def test_paper_numbers_spot_checks():
    t = paper_tables()
    assert t["table1"].frame.loc["mass=2", "mass=1"] == 0.75
    assert t["table2"].frame.loc["mass=8", "mass=2"] == 1.25
    assert t["table3"].frame.loc["mass=10", "rgsc"] == 0.93
    assert t["table4"].frame.loc["cart_mass=5,pole_mass=1", "oracle"] == 0.67
    assert t["table5"].frame.loc["Avg", "per"] == 4.72
    assert t["table6"].frame.loc["mass=4", "mass=8"] == 0.67
    # Table 7 headings are (pole, cart): row (0.1,5) is pole 0.1, cart 5.
    assert t["table7"].frame.loc["cart_mass=5,pole_mass=0.1", "cart_mass=5,pole_mass=1"] == 0.82


def test_unknown_paper_table():
    with pytest.raises(ValueError, match="table8"):
        load_paper_table("table8")


# -- our tables ----------------------------------------------------------------------------
def test_grid_report_shape_values_and_save(ctx):
    r = tables.grid_report("table1", ctx)
    n_train = 5 + sum(c in r.ours.index for c in CEILING_ROWS)
    assert r.ours.shape == (n_train, 11)
    assert list(r.ours.columns)[-1] == "Avg" and r.runs_done == r.runs_total == 15
    # planted: a mass-m policy succeeds on test masses <= m + 1
    assert r.ours.loc["mass=10", "mass=10"] == 1.0
    assert r.ours.loc["mass=2", "mass=1"] == 1.0
    assert r.oracle == "mass=10"
    assert r.diff.shape == (5, 11)
    assert np.isclose(r.diff.loc["mass=2", "mass=1"], 1.0 - 0.75)
    assert list(r.intervals["n_trials"]) == [3] * 5
    html = r._repr_html_()
    assert "ours − paper" in html and ctx.label in html
    paths = r.save()
    df = pd.read_csv(paths[0], index_col=0)
    assert df.shape == r.ours.shape
    assert (ctx.results_dir / "table1.meta.json").exists()


def test_table7_rows_in_the_papers_order(ctx):
    r = tables.grid_report("table7", ctx)
    assert list(r.ours.index[:12]) == list(load_paper_table("table7").frame.index)
    assert r.display_frame(r.ours).index[2] == "(0.1,5)"


def test_method_report(ctx):
    r = tables.method_report("table3", ctx)
    assert list(r.ours.columns[:5]) == ["oracle", "joint", "per", "td", "rgsc"]
    assert r.ours.index[-1] == "Avg" and r.oracle == "mass=10"
    assert set(r.intervals.index) == {"oracle (mass=10)", "joint", "per", "td", "rgsc", "rgsc_eta1"}
    r4 = tables.method_report("table4", ctx)
    assert list(r4.ours.index[:13]) == list(load_paper_table("table4").frame.index)
    r5 = tables.method_report("table5", ctx)
    assert r5.oracle == "mass=2"  # lowest error
    assert r5.ours.loc["Avg", "rgsc"] < r5.ours.loc["Avg", "joint"]


def test_overview(ctx):
    ov = tables.overview(ctx)
    assert list(ov.index) == list(PAPER_TABLE_NAMES)
    assert (ov["runs_done"] == ov["runs_total"]).all()


# -- claims --------------------------------------------------------------------------------
def test_claims_find_the_planted_structure(ctx):
    c = claims.check_claims(ctx)
    assert list(c.columns) == claims.COLUMNS[1:]
    v = c["verdict"]
    assert v["1a"] == claims.SUPPORTED  # heavier pendulums generalise better
    # pymunk's is judged on the test masses where its ceiling is above 0 (1-4) only
    assert v["1b"] in (claims.SUPPORTED, claims.INCONCLUSIVE)
    assert v["2a"] == claims.SUPPORTED  # heavier carts
    assert v["3"] == claims.SUPPORTED  # lighter balls (error grows with mass)
    assert v["4b"] == v["4c"] == claims.SUPPORTED  # RGSC beats PER and TD
    assert v["6b"] == claims.SUPPORTED  # ball-push: RGSC error 0.4 vs joint 0.65
    assert v["7a"] == v["7b"] == v["7c"] == claims.SUPPORTED  # one run vs the grid
    assert v["7d"] == claims.SUPPORTED  # 1 s of curriculum evaluations per 10-11 s of training
    assert v["8"] == claims.SUPPORTED  # the fabricated curricula drift from uniform
    assert "9" not in c.index  # the physics check is not a claim of the paper
    # the paper column is the same statistic on the paper's own tables
    selftest = claims.paper_self_test()
    # on the test masses where our ceiling is above 0 (1-5), the paper's Table 1 gives ρ 0.9
    assert c.loc["1a", "paper"] == pytest.approx(0.9)
    assert c.loc["5c", "paper"] == selftest.loc["5c", "ours"]
    assert c.loc["4a′", "paper"] == selftest.loc["4a", "ours"]  # the paper has one RGSC
    for cid in c.index:
        lo, hi = c.loc[cid, "ci_low"], c.loc[cid, "ci_high"]
        if np.isfinite(lo):
            assert lo <= hi
    claims.style_claims(c).to_html()


def test_claims_with_one_trial_are_insufficient(tmp_path):
    fabricate_store(tmp_path / "store", "smoke")
    c1 = ReportContext.create(
        "smoke",
        runs_dir=str(tmp_path / "store"),
        results_dir=str(tmp_path / "r"),
        figures_dir=str(tmp_path / "f"),
    )
    c = claims.check_claims(c1)
    assert c.loc["1a", "verdict"] == claims.INSUFFICIENT
    assert c.loc["4a", "verdict"] == claims.INSUFFICIENT


def test_claims_on_an_empty_store(tmp_path):
    c0 = ReportContext.create(
        "smoke",
        runs_dir=str(tmp_path / "empty"),
        results_dir=str(tmp_path / "r"),
        figures_dir=str(tmp_path / "f"),
    )
    c = claims.check_claims(c0)
    assert c["verdict"].str.fullmatch(r"waiting \((table\d|fig\d): 0 of \d+ runs.*\)").all()
    # read anyway, the claims have no data
    assert (claims.check_claims(c0, partial=True)["verdict"] == claims.INSUFFICIENT).all()
    r = tables.grid_report("table1", c0)
    assert (
        r.runs_done == 0
        and r.ours.drop(index=list(CEILING_ROWS), errors="ignore").isna().all().all()
    )
    assert "not finished" in " ".join(r.notes)


def test_verdict_rules():
    assert claims.verdict_greater(0.1, 0.5, 0.0, 3) == claims.SUPPORTED
    assert claims.verdict_greater(-0.5, -0.1, 0.0, 3) == claims.CONTRADICTED
    assert claims.verdict_greater(-0.1, 0.5, 0.0, 3) == claims.INCONCLUSIVE
    assert claims.verdict_greater(0.1, 0.5, 0.0, 1) == claims.INSUFFICIENT
    assert claims.verdict_at_most(0.0, 0.01, 0.01, 3) == claims.SUPPORTED
    assert claims.verdict_at_most(0.02, 0.05, 0.01, 3) == claims.CONTRADICTED


def test_spearman_matches_scipy():
    from scipy.stats import spearmanr

    rng = np.random.default_rng(0)
    x = np.array([1, 2, 2, 3, 5.0])
    ys = rng.integers(0, 3, size=(20, 5)).astype(float)
    ours = _spearman(x, ys)
    for y, r in zip(ys, ours, strict=True):
        ref = spearmanr(x, y).statistic if np.ptp(y) else np.nan
        assert (np.isnan(r) and np.isnan(ref)) or np.isclose(r, ref)


# -- figures -------------------------------------------------------------------------------
def test_figures_are_written_as_png_and_svg(ctx):
    r = tables.grid_report("table2", ctx)
    figures.table_figure(r)
    figures.learning_curves("table2", ctx)
    figures.learning_curves("table4", ctx)
    figures.curriculum_heatmaps("fig1", ctx)
    figures.curriculum_means(ctx)
    assert figures.checkpoint_curves("table2", ctx) is None  # no checkpoints in this profile
    for stem in (
        "table2_table",
        "table2_curves",
        "table4_curves",
        "fig1_curricula",
        "curricula_mean",
    ):
        for fmt in ("png", "svg"):
            p = ctx.figures_dir / f"{stem}.{fmt}"
            assert p.stat().st_size > 1000, p
    assert ctx.profile in (ctx.figures_dir / "fig1_curricula.svg").read_text()


@pytest.mark.parametrize("n", [2, 3, 6, 7, 40])
def test_the_learning_curves_interval_is_seaborns_bootstrap_to_the_bit(n):
    from seaborn._statistics import _percentile_interval
    from seaborn.algorithms import bootstrap

    from rgsc.reporting.curve_figures import PercentileCI

    rng = np.random.default_rng(n)
    ties = rng.integers(0, 3, n).astype(float)
    gaps = rng.normal(size=n)
    gaps[::3] = np.nan
    returns = rng.normal(-150, 40, n)
    for v in (returns, ties, gaps):
        theirs = _percentile_interval(bootstrap(pd.Series(v), func="mean", n_boot=500, seed=0), 95)
        ours = PercentileCI(95, n_boot=500, seed=0)(pd.Series(v))
        assert ours.tobytes() == np.asarray(theirs, dtype=float).tobytes(), v
    if n > 3:  # two or three values: every seed gives their extremes
        assert not np.array_equal(PercentileCI(95, 500, seed=1)(returns), PercentileCI()(returns))


def test_curriculum_frame(ctx):
    df = figures.curriculum_frame(["fig1", "table4"], ctx)
    joint = df[df["variable"] == "joint"]
    sums = joint.groupby(["experiment", "run", "step"])["probability"].sum()
    assert np.allclose(sums, 1.0)
    assert joint.groupby(["experiment", "run", "step"])["drawn"].sum().eq(1).all()
    cart = df[(df["experiment"] == "table4") & (df["variable"] == "cart_mass")]
    assert set(cart["setting"]) == {"cart_mass=1", "cart_mass=3", "cart_mass=5"}
    assert np.allclose(cart.groupby(["run", "step"])["probability"].sum(), 1.0)
    # a marginal's drawn arm is the cart mass of the joint arm drawn at the same step
    picked = joint[joint["drawn"] & (joint["experiment"] == "table4")].set_index(["run", "step"])
    hit = cart[cart["drawn"]].set_index(["run", "step"])["setting"]
    assert hit.index.is_unique and len(hit) == len(picked)
    assert all(hit[k] in picked.loc[k, "setting"].split(",") for k in hit.index)
    # rows interleave as the history reads: a step's joint rows, then each marginal's
    first = df[(df["experiment"] == "table4") & (df["run"] == cart["run"].iloc[0])]
    assert list(dict.fromkeys(first[first["step"] == 1]["variable"]))[0] == "joint"
    assert first["step"].is_monotonic_increasing
    assert df[df["experiment"] == "fig1"]["run"].nunique() == PROFILES["smoke"].figure_runs["fig1"]
    # env_step: where each bandit step ended in its run's learning curve
    run = joint["run"].iloc[0]
    spec = next(s for s in experiment_specs("fig1", ctx.profile) if s.hash == run)
    ends = ctx.store.load_curve(spec).groupby("bandit_step")["env_step"].max()
    mine = joint[joint["run"] == run].drop_duplicates("step").set_index("step")["env_step"]
    assert mine.to_dict() == ends.to_dict()


def _tidy(run: str, ends: list[int], probs: list[float]) -> pd.DataFrame:
    """:func:`figures.curriculum_frame` rows of one run with one arm: bandit step ``t`` ended
    at env step ``ends[t - 1]`` with probability ``probs[t - 1]``."""
    return pd.DataFrame(
        {"experiment": "table4", "run": run, "method": "rgsc", "trial": 0,
         "step": range(1, len(ends) + 1), "env_step": ends, "variable": "joint",
         "setting": "mass=1", "probability": probs, "drawn": True}
    )  # fmt: skip


def test_progress_frame_puts_runs_on_one_axis():
    # a: 4 equal bandit steps (each ends a quarter of training): its steps are the columns
    # b: 5 steps, 3 in the first quarter (short early episodes), 2 in the last
    a = _tidy("a", [25, 50, 75, 100], [0.1, 0.2, 0.3, 0.4])
    b = _tidy("b", [10, 20, 25, 90, 100], [0.5, 0.6, 0.7, 0.8, 0.9])
    out = curriculum_figures.progress_frame(pd.concat([a, b]), bins=4)
    got = {(r.run, r.step): r.probability for r in out.itertuples()}
    assert got == pytest.approx(
        {("a", 1): 0.1, ("a", 2): 0.2, ("a", 3): 0.3, ("a", 4): 0.4, ("b", 1): 0.6, ("b", 4): 0.85}
    )  # b: one row per quarter it has steps in, their mean; none in its 2nd and 3rd
    # a run's last step is 100%; a step ending a hair past a quarter falls in the next one
    c = curriculum_figures.progress_frame(_tidy("c", [1, 301, 1200], [0.2, 0.3, 0.4]), bins=4)
    assert list(c["step"]) == [1, 2, 4]


def test_save_table_compressed_gives_the_same_bytes_and_one_file(ctx):
    frame = pd.DataFrame({"x": [1, 2], "p": [1 / 3, 2 / 3]})
    plain = ctx.save_table(frame, "packing", index=False)
    assert plain.name == "packing.csv"
    packed = ctx.save_table(frame, "packing", index=False, compressed=True, float_format="%.6g")
    assert packed.name == "packing.csv.gz" and not plain.exists()  # a table has one file
    first = packed.read_bytes()
    ctx.save_table(frame, "packing", index=False, compressed=True, float_format="%.6g")
    assert packed.read_bytes() == first  # no time stamp in the gzip header
    back = pd.read_csv(packed)
    assert list(back["p"]) == [0.333333, 0.666667]
    meta = json.loads((ctx.results_dir / "packing.meta.json").read_text())
    assert meta["float_format"] == "%.6g"
    ctx.save_table(frame, "packing", index=False)
    assert plain.exists() and not packed.exists()
    assert "float_format" not in json.loads((ctx.results_dir / "packing.meta.json").read_text())


@pytest.mark.parametrize("steps", [10, curriculum_figures.RASTER_CELLS])
def test_large_heatmaps_are_drawn_as_images_in_the_svg(steps, tmp_path):
    import io

    import matplotlib.pyplot as plt

    frame = pd.concat(
        _tidy("a", list(range(1, steps + 1)), [p] * steps).assign(setting=f"mass={m}")
        for m, p in ((1, 0.4), (2, 0.6))
    )
    fig, ax = plt.subplots()
    curriculum_figures._heat(ax, frame, ["mass=1", "mass=2"], "", cbar=False, span=0.2)
    buf = io.StringIO()
    fig.savefig(buf, format="svg")
    plt.close(fig)
    assert ("<image" in buf.getvalue()) == (2 * steps > curriculum_figures.RASTER_CELLS)


def test_compute_cost(ctx):
    cc = claims.compute_cost(ctx)
    assert list(cc.index) == ["pendulum", "cart-pole", "ball-push"]
    assert list(cc["policies_in_grid"]) == [5, 12, 5]
    # fabricated: 300 env steps per training episode; the records name no machine, so no
    # seconds are compared (test_compute_sets_seconds_against_each_other_only_on_one_machine)
    row = cc.loc["cart-pole"]
    budget = experiment_specs("table7", ctx.profile)[0].budget_episodes
    assert row["oracle_env_steps"] == 12 * 300 * budget
    rgsc_steps = row["rgsc_env_steps"] + row["rgsc_eval_env_steps"]
    assert row["steps_ratio"] == pytest.approx(rgsc_steps / row["oracle_env_steps"])
    assert pd.isna(row.get("ratio", np.nan))


def _amend_timings(store: RunStore, spec, **fields) -> None:
    """Add ``fields`` to a finished run's ``timings.json``, with its checksum in ``DONE``
    updated as the store writes it."""
    path = store.run_dir(spec) / "timings.json"
    path.write_text(json.dumps({**json.loads(path.read_text()), **fields}))
    done = json.loads((path.parent / "DONE").read_text())
    done["files"]["timings.json"] = hashlib.sha256(path.read_bytes()).hexdigest()
    (path.parent / "DONE").write_text(json.dumps(done))


def test_compute_sets_seconds_against_each_other_only_on_one_machine(tmp_path):
    """Records that name no machine, or the grid's runs on one CPU and RGSC's on another:
    their seconds are not compared and the verdict rests on env steps; once one CPU has run
    the whole grid and an RGSC run, the seconds compared are that CPU's alone."""
    from rgsc.reporting.claims.verdicts import verdict_at_most

    store = fabricate_store(tmp_path / "store", "smoke")
    grid = [s for s in experiment_specs("table1", "smoke") if s.method == "fixed"]
    rgsc = [s for s in experiment_specs("table3", "smoke") if s.method == "rgsc"]
    c = ReportContext.create(
        "smoke",
        runs_dir=str(tmp_path / "store"),
        results_dir=str(tmp_path / "res"),
        figures_dir=str(tmp_path / "fig"),
    )
    # records that do not name their machine are not known to share one
    row = claims.compute_cost(c).loc["pendulum"]
    assert pd.isna(row.get("ratio", np.nan)) and row["rgsc_machines"] == "unrecorded"
    for spec in grid:
        _amend_timings(store, spec, machine="cpu A", train_s=10.0)
    for spec in rgsc:
        _amend_timings(store, spec, machine="cpu B", train_s=1000.0)
    c.store.refresh()  # a report context reads its store once; these records changed since
    row = claims.compute_cost(c).loc["pendulum"]
    assert pd.isna(row.get("ratio", np.nan)) and row["steps_ratio"] < 1
    claim = next(v for v in claims.compute_claims(claims.compute_cost(c)) if v.id == "7a")
    assert claim.ours == pytest.approx(row["steps_ratio"]) and "env steps" in claim.statistic
    assert claim.verdict == verdict_at_most(
        row["steps_ratio_ci_low"], row["steps_ratio_ci_high"], 1.0, int(row["n_trials"])
    )
    assert "seconds not compared" in claim.note and "cpu A" in claim.note
    figures.compute_figure(claims.compute_cost(c), c)  # draws the steps, says why not seconds

    _amend_timings(store, rgsc[0], machine="cpu A", train_s=1000.0)  # 1 of 2 RGSC runs on A
    c.store.refresh()
    row = claims.compute_cost(c).loc["pendulum"]
    assert row["seconds_on"] == "cpu A"
    assert row["rgsc_s"] == pytest.approx(1001.0)  # the cpu-B run is left out
    assert row["oracle_train_s"] == pytest.approx(10.0 * len({s.train_label for s in grid}))
    assert row["ratio"] == pytest.approx(row["rgsc_s"] / row["oracle_train_s"])


def test_differences_give_each_contradicted_claim_the_reasons_its_records_show():
    verdicts = pd.DataFrame(
        [
            ("5a", "RGSC within 1% of the oracle", "table3", 0.007, 0.08, 0.04, 0.13,
             "contradicted", "0.03 (default)"),
            ("5a′", "RGSC η = 1 within 1%", "table3", 0.007, 0.07, 0.03, 0.12, "contradicted",
             "1 (as printed)"),
            ("8", "curricula not uniform", "table3 (fig1, fig6)", np.nan, 0.06, 0.05, 0.07,
             "inconclusive", "0.03 (default)"),
            ("1b", "pymunk: heavier generalise", "table6", 0.97, -0.5, -0.9, -0.1,
             "contradicted", ""),
            ("1a", "gym: heavier generalise", "table1", 1.0, 0.3, 0.05, 0.8, "supported", ""),
        ],
        columns=["id", "claim", "source", "paper", "ours", "ci_low", "ci_high", "verdict", "eta"],
    ).set_index("id")  # fmt: skip
    ceiling = pd.DataFrame(
        {"table": ["table3", "table3", "table1", "table6"],
         "status": ["success above ceiling"] * 3 + ["ceiling not available: no controller"]}
    )  # fmt: skip
    rule = pd.DataFrame(
        {"settles_within_cap": [True, True], "plateau_step": [60000, 150000],
         "twice_checked": [True, False]},
        index=["rgsc/Pendulum-v0", "rgsc/PymunkPendulum-v0"],
    )  # fmt: skip
    missed = {c["id"]: c for c in results_claims.contradicted(verdicts, ceiling, rule)}
    assert list(missed) == ["5a", "5a′", "1b"]  # 1a is supported
    five = "\n".join(missed["5a"]["reasons"])
    assert "the paper reports 2 cells of table3 better" in five
    assert missed["5a"]["ours"] == "ours 0.080 [0.040, 0.130]"
    both = pd.Series({"id": "7x", "source": "table1+table3", "verdict": "contradicted"})
    assert (
        "3 cells (1 in table1, 2 in table3) better"
        in results_claims.reasons(both, verdicts, ceiling, rule)[0]
    )
    assert "with η = 1 (claim 5a′) the verdict is contradicted, so η is not the reason" in five
    assert "claim 8: inconclusive" in five and "budget" not in five and "stand-in" not in five
    pymunk = "\n".join(missed["1b"]["reasons"])
    assert "did not reach twice rgsc/PymunkPendulum-v0's budget" in pymunk
    assert "stand-in" in pymunk and "ceiling" not in pymunk and "η" not in pymunk
    assert results_tables.budget_caveat("rgsc/Pendulum-v0", rule) is None  # checked plateau
    assert results_tables.budget_caveat("rgsc/BallPush-v0", rule) is None  # not in the study
    kept = verdicts[verdicts["verdict"] != "contradicted"]
    assert results_claims.contradicted(kept, ceiling, rule) == []


def test_checkpoint_legend_follows_the_experiments_order(tmp_path):
    """Train masses in the legend read 2, 4, …, 10 (not sorted as strings: 10, 2, 4, …)."""
    import pandas as pd

    from rgsc.experiments.plan import experiment_specs
    from rgsc.files import atomic_write_text

    store = fabricate_store(tmp_path / "store", "smoke")
    for spec in experiment_specs("table1", "smoke"):
        d = store.run_dir(spec)
        ev = pd.read_csv(d / "eval.csv")
        ck = pd.concat([ev.assign(episode=e, env_step=200 * e) for e in (1, 2)])
        atomic_write_text(d / "checkpoints.csv", ck.to_csv(index=False))
    dirs = {k: str(tmp_path / k) for k in ("store", "res", "fig")}
    c = ReportContext.create(
        "smoke", runs_dir=dirs["store"], results_dir=dirs["res"], figures_dir=dirs["fig"]
    )
    fig = figures.checkpoint_curves("table1", c)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels == sorted(labels, key=float) and len(labels) >= 2, labels


def test_results_page_shows_unfinished_tables_as_run_counts(tmp_path):
    """RESULTS.md: a finished table has numbers; one with a run missing shows "n of N runs"
    and no numbers; the page is a function of the store (the same bytes twice)."""
    from rgsc.experiments.plan import experiment_specs
    from rgsc.reporting import claims, results_page

    store = fabricate_store(tmp_path / "store", "smoke")
    missing = experiment_specs("table5", "smoke")[-1]
    (store.run_dir(missing) / "DONE").unlink()
    # one record names its machine and date, the others predate those fields
    _amend_timings(store, experiment_specs("table1", "smoke")[0], machine="vm (CPU X, 2 cores)",
                   finished_utc="2026-01-02T03:04:05+00:00")  # fmt: skip
    c = ReportContext.create(
        "smoke",
        runs_dir=str(tmp_path / "store"),
        results_dir=str(tmp_path / "res"),
        figures_dir=str(tmp_path / "fig"),
    )
    compute, ceiling = claims.compute_cost(c), claims.ceiling_check(c)
    verdicts = claims.check_claims(c, compute=compute)
    page = results_page.write_results(c, verdicts, compute, ceiling)
    assert page == tmp_path / "res" / "RESULTS.md"
    text = page.read_text()
    older = c.runs["unrecorded"]
    assert list(c.runs["per_machine"]) == ["vm (CPU X, 2 cores)"] and older == c.runs["done"] - 1
    assert f"(and {older} earlier runs, unrecorded)" in c.label
    assert text.startswith("# Results: the `smoke` profile — ")
    head = next(line for line in text.splitlines() if "runs** of the `smoke`" in line)
    assert "made between 2026-01-02T03:04:05+00:00 and " in head
    assert "(UTC) on vm (CPU X, 2 cores); " in head
    assert c.runs["unrecorded_budget"] == 0  # the synthetic store has no budget study
    assert f"; {older} experiment runs predate recording their machine and date." in head
    assert f"finished, and 0 of {len(budget_specs('smoke'))} of the budget study." in head
    n5 = len(experiment_specs("table5", "smoke"))
    section = text.split("\n**Table 5")[1].split("\n#")[0]
    assert f"**{n5 - 1} of {n5} runs** are finished" in section and "|" not in section
    t1 = text.split("\n**Table 1")[1].split("\n**Table")[0]
    assert "| train | ours | 95% interval | n | paper |" in t1 and "| ceiling | " in t1
    assert "budget:" not in t1  # no budget study has run in this store
    # a finished table whose env's budget is no plateau says so beside its numbers
    unsettled = pd.DataFrame(
        {"settles_within_cap": [False], "plateau_step": [np.nan], "twice_checked": [True]},
        index=["rgsc/Pendulum-v0"],
    )
    notes = results_tables.table_block(tables.report("table1", c), unsettled)["notes"]
    assert "budget: rgsc/Pendulum-v0's curves do not settle within this profile's" in notes[-1]
    assert "## Claims" in text and "| 4a′ |" in text
    assert "The same statistics on the paper's own Tables 1–7" in text
    assert "[claims.csv](claims.csv)" in text and "[claims_selftest.csv](" in text
    # the page opens on the claims summary figure, drawn beside it, as is the physics check
    for stem in ("claims_summary", "physics_check"):
        for fmt in ("png", "svg"):
            assert (tmp_path / "fig" / f"{stem}.{fmt}").stat().st_size > 1000
    first = text.split("\n## ")[0]
    assert "claims_summary.png)" in first and "runs finished" in first.splitlines()[0]
    order = ["claims_summary.png", "## What reproduces", "## Claims", "## Our tables",
             "## Physics check", "## Where the paper", "## Compute", "## Provenance"]  # fmt: skip
    assert [text.index(h) for h in order] == sorted(text.index(h) for h in order)
    physics = text.split("## Physics check")[1].split("\n## ")[0]
    assert "physics_check.png)" in physics and "[ceiling_check.csv](ceiling_check.csv)" in physics
    assert "| table | row |" not in physics  # a figure and a link, not the rows
    # compute: its numbers are a link away (compute.csv), the figure beside it once drawn
    comp = text.split("## Compute")[1].split("\n## ")[0]
    assert "[compute.csv](compute.csv)" in comp and "| total |" in comp
    # every pendulum cell above the ceiling says how often a random draw of starts reaches it
    pend = ceiling[ceiling["table"].isin(["table1", "table3", "table6"])]
    assert len(pend) and pend["random_met"].between(0, 1).all()
    assert (pend["random_met"] <= pend["random_not_excluded"]).all()
    assert ceiling.loc[~ceiling.index.isin(pend.index), "random_met"].isna().all()
    claims_part = text.split("## Claims")[1].split("\n## ")[0]
    assert not any(line.startswith("| 9 |") for line in claims_part.splitlines())
    # a claim on the unfinished table waits, without numbers; one on finished tables does not
    row6b = next(line for line in text.splitlines() if line.startswith("| 6b |"))
    cells = [c.strip() for c in row6b.strip("|").split("|")]
    assert cells[2] == f"waiting (table5: {n5 - 1} of {n5} runs)"
    assert cells[3] == "–"  # ours and its interval
    row1a = next(line for line in text.splitlines() if line.startswith("| 1a |"))
    assert "waiting" not in row1a
    ablation = text.split("## K ablation (not in the paper)")[1].split("\n## ")[0]
    assert "runs are finished." in ablation and "| K = 1 |" in ablation
    assert "| (K = 1) − (K = 2) |" in ablation  # smoke's K is 2
    # no figure drawn here: the mean curricula show as a run count
    means = {
        s.hash
        for n in curriculum_figures.MEAN_SOURCES
        for s in experiment_specs(n, "smoke")
        if column_of(s) == "rgsc"
    }
    done = len(means & store.done_hashes())
    assert f"- {results_page.MEAN_CURRICULA}: {done} of {len(means)} runs" in text
    assert results_page.results_markdown(c, verdicts, compute, ceiling, page) == text
    # rebuilt, the page and its figures are the same bytes
    figs = {p.name: p.read_bytes() for p in (tmp_path / "fig").iterdir()}
    assert results_page.write_results(c, verdicts, compute, ceiling).read_text() == text
    assert {p.name: p.read_bytes() for p in (tmp_path / "fig").iterdir()} == figs
    # verdicts read off the unfinished table (partial=True) still wait on the page
    partial = claims.check_claims(c, compute=compute, partial=True)
    assert not partial.loc["6b", "verdict"].startswith("waiting")
    assert results_page.results_markdown(c, partial, compute, ceiling, page) == text
    # a K = 1 run missing: the section counts runs and shows no numbers
    (store.run_dir(experiment_specs("ablation_k", "smoke")[-1]) / "DONE").unlink()
    c.store.refresh()  # a report context reads its store once
    ablation = results_page.results_markdown(c, verdicts, compute, ceiling, page)
    ablation = ablation.split("## K ablation (not in the paper)")[1].split("\n## ")[0]
    assert "numbers appear when all are" in ablation and "|" not in ablation


def test_results_page_shows_the_mean_curricula_once_drawn(ctx):
    figures.curriculum_means(ctx)
    page = results_page.results_path(ctx)
    _, means = results_page._heatmaps(ctx, page)
    assert means["title"] == results_page.MEAN_CURRICULA
    fig, table = ctx.figures_dir / "curricula_mean.png", ctx.results_dir / "curricula.csv.gz"
    assert means["figure"] == os.path.relpath(fig, page.parent)
    assert means["table"] == {
        "name": "curricula.csv.gz",
        "link": os.path.relpath(table, page.parent),
    }


def test_compute_figure_of_a_store_with_no_finished_grid(tmp_path):
    """A paper sweep under way: no grid and RGSC pair is finished, so the compute table has
    no timing columns; the figure says so instead of failing."""
    c = ReportContext.create(
        "smoke", runs_dir=str(tmp_path / "empty"), results_dir=str(tmp_path / "res"),
        figures_dir=str(tmp_path / "fig"),
    )  # fmt: skip
    compute = claims.compute_cost(c)
    assert "oracle_train_s" not in compute
    figures.compute_figure(compute, c)
    assert (tmp_path / "fig" / "compute.png").stat().st_size > 0


def test_outputs_are_a_function_of_the_records(tmp_path):
    """Two rebuilds from one store write the same bytes (tables, their meta, PNG and SVG):
    outputs carry the runs' own dates and machines, never the rebuild's."""
    import time

    store = fabricate_store(tmp_path / "store", "smoke")
    outs = []
    for i in (1, 2):
        c = ReportContext.create(
            "smoke", runs_dir=str(tmp_path / "store"), results_dir=str(tmp_path / f"res{i}"),
            figures_dir=str(tmp_path / f"fig{i}"),
        )  # fmt: skip
        tables.report("table1", c).save()
        figures.curriculum_heatmaps("fig1", c)
        outs.append(c)
        time.sleep(1.1)  # a rebuild a second later must not differ
    assert store.root.exists()
    for a in sorted((tmp_path / "res1").iterdir()):
        assert a.read_bytes() == (tmp_path / "res2" / a.name).read_bytes(), a.name
    for a in sorted((tmp_path / "fig1").iterdir()):
        assert a.read_bytes() == (tmp_path / "fig2" / a.name).read_bytes(), a.name
    meta = json.loads((tmp_path / "res1" / "table1.meta.json").read_text())
    assert "run_store" not in meta and "created" not in meta and meta["runs"]["done"] > 0


def test_a_notebook_opened_as_it_is_reads_the_committed_records(tmp_path, monkeypatch):
    """Empty profile and store: paper where its committed store holds every run of the
    notebook's experiments, else quick, from data/runs/<profile>. The data folder is a
    stand-in, so the answer does not move as the real paper records are committed."""
    import rgsc.paths
    from rgsc.reporting.context import default_profile

    data = tmp_path / "data"
    monkeypatch.delenv("RGSC_RUNS", raising=False)
    monkeypatch.setattr(rgsc.paths, "DATA", data)
    (data / "runs" / "quick").mkdir(parents=True)
    kw = {"results_dir": str(tmp_path / "res"), "figures_dir": str(tmp_path / "fig")}
    c = ReportContext.create("", experiments=["table1"], **kw)
    assert (c.profile, c.store.root) == ("quick", (data / "runs" / "quick").resolve())
    # a paper store holding all of Table 1 but one run (fabricated) leaves Table 1 on quick
    store = fabricate_store(data / "runs" / "paper", "paper")
    missing = experiment_specs("table1", "paper")[0]
    done = store.run_dir(missing) / "DONE"
    marker = done.read_bytes()
    done.unlink()
    assert default_profile(["table1"]) == "quick" and default_profile([]) == "paper"
    done.write_bytes(marker)
    assert default_profile(["table1"]) == "paper" and default_profile([]) == "paper"
    c = ReportContext.create("", experiments=["table1"], **kw)
    assert (c.profile, c.store.root) == ("paper", (data / "runs" / "paper").resolve())


def test_table4_has_the_papers_two_heading_columns(ctx):
    r = tables.method_report("table4", ctx)
    disp = r.display_frame(r.ours)
    assert list(disp.index.names) == ["test cart", "test pole"]
    assert list(disp.index[:5]) == [
        ("1", "0.1"),
        ("1", "0.25"),
        ("1", "0.5"),
        ("1", "1"),
        ("3", "0.1"),
    ]
    assert disp.index[-1] == ("Avg", "")
    md = results_page.markdown_table(disp)
    assert md.startswith("| test cart | test pole | Oracle |")
    fig = figures.table_figure(r)
    texts = {t.get_text() for t in fig.axes[0].texts}
    assert {"1", "3", "5", "Avg", "test cart", "test pole"} <= texts
    # Table 7 keeps the paper's "(pole,cart)" labels
    t7 = tables.grid_report("table7", ctx)
    assert t7.display_frame(t7.ours).index[0] == "(0.1,1)"


def test_pendulum_tables_show_the_random_start_ceiling(ctx):
    met, open_ = CEILING_MET, CEILING_OPEN
    t1, t6 = tables.grid_report("table1", ctx), tables.grid_report("table6", ctx)
    t3, t7 = tables.method_report("table3", ctx), tables.grid_report("table7", ctx)
    # fabricated: one start in three fails (and gym's bound excludes it), draws of 2 starts
    assert np.isclose(t1.ours.loc[met, "mass=1"], 4 / 9, atol=0.02)
    assert np.isclose(t1.ours.loc[open_, "mass=1"], 4 / 9, atol=0.02)
    assert met in t6.ours.index and open_ not in t6.ours.index  # pymunk: no bound
    assert {met, open_} <= set(t3.ours.columns) and met not in t7.ours.index
    assert "random-start ceiling" in t1.ceiling_status and "no bound" in t6.ceiling_status
    assert t1.diff.shape == (5, 11) and t1.oracle == "mass=10"  # the new rows are no policies


def test_environment_figures_rebuild_byte_for_byte(tmp_path):
    from rgsc.reporting import env_figures

    made = []
    for d in ("a", "b"):
        c = ReportContext.create(
            "smoke", runs_dir=str(tmp_path / "s"), results_dir=str(tmp_path / d),
            figures_dir=str(tmp_path / d),
        )  # fmt: skip
        env_figures.env_figure("fig4", c)
        made.append({p.name: p.read_bytes() for p in (tmp_path / d).glob("fig4_*")})
    assert set(made[0]) == {"fig4_cartpole.png", "fig4_cartpole.svg"} and made[0] == made[1]
    assert [s for s in env_figures.light_and_heavy("table7")] == [
        {"pole_mass": 0.1, "cart_mass": 1.0},
        {"pole_mass": 1.0, "cart_mass": 5.0},
    ]
    with pytest.raises(ValueError, match="fig9"):
        env_figures.env_figure("fig9", c)


# -- the K ablation ------------------------------------------------------------------------
def test_k_ablation_report(ctx):
    """Per K (increasing; smoke's K is 2): success per test mass, Avg with its interval, the
    difference K = 1 − K = 2 with its interval, and the compute, saved with its meta."""
    from rgsc.reporting import ablation

    r = ablation.ablation_report(ctx)
    assert r.finished and r.ks == {"rgsc_k1": 1, "rgsc": 2}
    assert list(r.success.columns[:3]) == ["oracle", "K = 1", "K = 2"]
    assert list(r.success.index) == [f"mass={m}" for m in range(1, 11)] + ["Avg"]
    # the K = 2 column is Table 3's RGSC column, run for run
    t3 = tables.method_report("table3", ctx)
    assert r.success["K = 2"].equals(t3.ours["rgsc"].rename("K = 2"))
    trials = r.table.trials.set_index("method")["value"]
    diff = r.summary.loc["(K = 1) − (K = 2)"]
    assert diff["mean"] == pytest.approx(trials["rgsc_k1"].mean() - trials["rgsc"].mean())
    assert diff["ci_low"] <= diff["mean"] <= diff["ci_high"] and diff["n_trials"] == 3
    assert r.summary.loc["K = 1", "mean"] == pytest.approx(r.success.loc["Avg", "K = 1"])
    per_test = r.per_test.loc[1].reindex(r.success.index[:-1])
    assert np.allclose(per_test["mean"], r.success["K = 1"].iloc[:-1])
    assert (per_test["ci_low"] <= per_test["mean"]).all() and (per_test["n_trials"] == 3).all()
    # fabricated: 4 training episodes; K = 1 takes 4 bandit steps, K = 2 two, each evaluating
    # from K starts before and after: more payoffs from fewer starts, the same env steps
    length = ENVS["rgsc/Pendulum-v0"][1]
    assert list(r.compute["bandit_steps"]) == [4.0, 2.0]
    assert list(r.compute["train_env_steps"]) == [1200.0, 1200.0]
    assert list(r.compute["eval_env_steps"]) == [4 * 2 * 1 * length, 2 * 2 * 2 * length]
    assert (r.compute["env_steps"] == 1200.0 + 8 * length).all()
    assert "profile synthetic-test" in r.title and "K = 1: 3 trials" in r.title
    assert "K = 1" in r._repr_html_() and "<table" in r._repr_html_()
    paths = r.save()
    assert [p.name for p in paths] == [
        "ablation_k.csv", "ablation_k_intervals.csv", "ablation_k_per_test.csv",
        "ablation_k_compute.csv",
    ]  # fmt: skip
    saved = pd.read_csv(paths[1], index_col=0)
    assert saved.loc["(K = 1) − (K = 2)", "mean"] == pytest.approx(diff["mean"])
    meta = json.loads((ctx.results_dir / "ablation_k.meta.json").read_text())
    assert meta["runs_done"] == meta["runs_total"] == r.runs_total
    assert meta["K"] == {"K = 1": "rgsc_k1", "K = 2": "rgsc"}


def test_k_ablation_figure(ctx):
    from rgsc.reporting import ablation

    fig = figures.ablation_figure(ablation.ablation_report(ctx))
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels[0].startswith("K = 1 (3 trials): Avg") and labels[1].startswith("K = 2 (3")
    assert labels[-1] == METHOD_NAMES[CEILING]
    assert "profile synthetic-test" in fig.axes[0].get_title()
    assert fig.axes[0].get_xlabel() == "test mass"
    for fmt in ("png", "svg"):
        assert (ctx.figures_dir / f"ablation_k.{fmt}").stat().st_size > 1000


def test_k_ablation_with_a_run_missing_shows_run_counts_only(tmp_path):
    """One K = 1 run not finished: the report, its files and the figure say "n of N runs"
    and carry no numbers."""
    from rgsc.experiments.profiles import column_of
    from rgsc.reporting import ablation

    store = fabricate_store(tmp_path / "store", "smoke")
    specs = experiment_specs("ablation_k", "smoke")
    missing = next(s for s in specs if column_of(s) == "rgsc_k1")
    (store.run_dir(missing) / "DONE").unlink()
    c = ReportContext.create(
        "smoke", runs_dir=str(tmp_path / "store"), results_dir=str(tmp_path / "res"),
        figures_dir=str(tmp_path / "fig"),
    )  # fmt: skip
    r = ablation.ablation_report(c)
    n = len(specs)
    assert not r.finished and r.status.startswith(f"{n - 1} of {n} runs are finished")
    page = r._repr_html_()
    assert f"{n - 1} of {n} runs" in page and "<table" not in page
    assert repr(r).endswith(r.status)
    for p in r.save():
        frame = pd.read_csv(p, index_col=0).drop(columns=["test"], errors="ignore")
        assert len(frame) and frame.isna().all().all(), p.name  # the shape, no numbers
    meta = json.loads((tmp_path / "res" / "ablation_k_compute.meta.json").read_text())
    assert (meta["runs_done"], meta["runs_total"]) == (n - 1, n)
    fig = figures.ablation_figure(r)
    assert f"{n - 1} of {n} runs" in " ".join(t.get_text() for t in fig.axes[0].texts)
    assert (tmp_path / "fig" / "ablation_k.png").stat().st_size > 0


def test_results_page_counts_runs_per_machine_and_unrecorded_budget_runs_apart():
    """The first line says how many runs each machine made, and counts the runs that predate
    recording their machine where they belong: the experiments' and the budget study's."""
    from rgsc.reporting.results_provenance import runs_sentence as _runs_sentence
    from rgsc.reporting.results_provenance import unrecorded as _unrecorded

    prov = {"per_machine": {"vm": 1}, "unrecorded": 0, "unrecorded_budget": 16}
    assert (
        _unrecorded(prov)
        == "; 16 runs of the budget study predate recording their machine and date"
    )
    prov = {"per_machine": {"vm": 1}, "unrecorded": 3, "unrecorded_budget": 2}
    assert _unrecorded(prov) == (
        "; 3 experiment runs and 2 runs of the budget study predate recording their machine "
        "and date"
    )
    assert _unrecorded({"per_machine": {}, "unrecorded": 3, "unrecorded_budget": 2}) == ""
    prov = {"done": 5, "total": 9, "budget_done": 2, "budget_total": 4, "first": "t0",
            "last": "t1", "per_machine": {"A": 4, "B": 2}, "unrecorded": 0,
            "unrecorded_budget": 1}  # fmt: skip
    assert _runs_sentence(prov, "paper") == (
        "**5 of 9 runs** of the `paper` profile are finished, and 2 of 4 of the budget study. "
        "They were made between t0 and t1 (UTC): 4 on A, 2 on B; 1 run of the budget study "
        "predates recording their machine and date."
    )
    # labels with and without the CPU's generation: the older kind is explained
    prov["per_machine"] = {
        "vm (AMD EPYC, 2 cores)": 4,
        "vm (AMD EPYC, family 25 model 17, 2 cores)": 2,
    }
    assert _runs_sentence(prov, "paper").endswith(
        "4 on vm (AMD EPYC, 2 cores), 2 on vm (AMD EPYC, family 25 model 17, 2 cores); 1 run "
        "of the budget study predates recording their machine and date. A label without "
        "`family F model M` predates its recording and may cover more than one CPU generation."
    )
    prov.update(per_machine={}, budget_total=0)
    assert _runs_sentence(prov, "paper") == (
        "**5 of 9 runs** of the `paper` profile are finished. Their records do not name their "
        "machine or date."
    )


def test_output_label_counts_unrecorded_budget_runs_apart(tmp_path):
    """The footer of every figure and table names the budget study's unrecorded runs as
    such, as RESULTS.md does, not as "earlier" experiment runs."""
    c = ReportContext("paper", RunStore(tmp_path), tmp_path, tmp_path)
    c.runs = {"per_machine": {"vm": 140}, "last": "t", "unrecorded": 16, "unrecorded_budget": 16}
    made = "runs made on vm (and 16 budget-study runs, unrecorded)"
    assert c.label == f"profile paper · {made} · newest t"
    c.runs.update(unrecorded=19)
    assert "(and 3 earlier runs and 16 budget-study runs, unrecorded)" in c.label
    c.runs.update(unrecorded=0, unrecorded_budget=0)
    assert c.label == "profile paper · runs made on vm · newest t"


def test_a_report_lists_the_finished_runs_once_and_reads_each_file_once(tmp_path, monkeypatch):
    """Over a notebook's worth of tables, claims and figures (and the status and export
    tables beside them), the context's store lists its finished runs once, checksums no file
    (``rgsc verify`` does) and reads each record file once."""
    import rgsc.experiments.store as store_mod
    from rgsc.experiments.results import status_table

    fabricate_store(tmp_path / "runs_dir", "smoke")
    listings, hashed, reads = [], [], []
    list_runs, sha256, read = RunStore.done_hashes, store_mod._sha256, store_mod.read_record_text
    monkeypatch.setattr(RunStore, "done_hashes", lambda s: listings.append(1) or list_runs(s))
    monkeypatch.setattr(store_mod, "_sha256", lambda p: hashed.append(p) or sha256(p))
    monkeypatch.setattr(store_mod, "read_record_text", lambda p: reads.append(p) or read(p))
    dirs = {k: str(tmp_path / k) for k in ("runs_dir", "results_dir", "figures_dir")}
    c = ReportContext.create("smoke", **dirs)
    for name in ("table1", "table3"):
        c.status(name)
        report = tables.grid_report(name, c) if name == "table1" else tables.method_report(name, c)
        report.save()
        claims.claims_for(name, c)
        figures.learning_curves(name, c)
        figures.checkpoint_curves(name, c)
    figures.curriculum_heatmaps("fig1", c)
    status_table("smoke", c.store)
    assert len(listings) == 1 and not hashed
    assert reads and len(reads) == len(set(reads)), "a record file was read twice"


def test_a_kernel_waits_for_the_ceiling_another_is_computing(tmp_path, monkeypatch):
    """Two notebooks that need one ceiling at once: the second waits for the first's file
    (held lock) and reads it, rather than computing it again."""
    import threading
    import time

    from rgsc.files import atomic_write_text, locked
    from rgsc.reporting import build_cache, ceilings

    monkeypatch.setenv("RGSC_CACHE", str(tmp_path))
    monkeypatch.setattr(ceilings, "ceiling_rows", lambda *a, **k: pytest.fail("computed twice"))
    args = ("rgsc/Pendulum-v0", ((("mass", 1.0),),), 2)
    ceilings._ceiling_cached.cache_clear()
    path = build_cache.entry("ceilings", list(args), ceilings.CEILING_CODE)
    path.parent.mkdir(parents=True)
    got = []
    with locked(path.with_name(path.name + ".lock")):  # the first kernel, computing
        waiter = threading.Thread(target=lambda: got.append(ceilings._ceiling_cached(*args)))
        waiter.start()
        time.sleep(0.3)
        assert waiter.is_alive() and not got
        atomic_write_text(path, json.dumps([["mass=1", "success", 0.25]]))
    waiter.join(10)
    assert got == [(("mass=1", "success", 0.25),)]
    ceilings._ceiling_cached.cache_clear()


def test_reference_ceilings_are_computed_once_per_code_version(tmp_path, monkeypatch):
    """A second kernel reads the first one's ceiling to the bit; other code is another entry."""
    from rgsc.reporting import build_cache, ceilings

    monkeypatch.setenv("RGSC_CACHE", str(tmp_path))
    args = ("rgsc/CartPoleContinuous-v0", ((("cart_mass", 1.0), ("pole_mass", 1.0)),), 2)
    ceilings._ceiling_cached.cache_clear()
    first = ceilings._ceiling_cached(*args)
    assert len(list(tmp_path.rglob("*.json"))) == 1

    def no_rollouts(*a, **k):
        raise AssertionError("the cached ceiling was recomputed")

    monkeypatch.setattr(ceilings, "ceiling_rows", no_rollouts)
    ceilings._ceiling_cached.cache_clear()
    assert ceilings._ceiling_cached(*args) == first

    monkeypatch.setattr(build_cache, "code_fingerprint", lambda code: "other code")
    ceilings._ceiling_cached.cache_clear()
    with pytest.raises(AssertionError, match="recomputed"):
        ceilings._ceiling_cached(*args)
    ceilings._ceiling_cached.cache_clear()
