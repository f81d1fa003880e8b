"""The budget study's read-back: the plateau rule on curves of known shape, and the study's
notebook functions on a tiny real study (smoke profile)."""

from __future__ import annotations

import dataclasses

import pandas as pd
import pytest

from rgsc.experiments import run_sweep
from rgsc.experiments.plan import budget_specs, probe_specs
from rgsc.experiments.profiles import PROFILES
from rgsc.files import atomic_write_json
from rgsc.reporting import ReportContext, budget_figures, budgets


def _frame(env_id: str, train: str, metric: str, values: list[float], every: int = 100):
    """Two seeds with the same curve: ``values`` at checkpoints every ``every`` steps."""
    rows = []
    for trial in (0, 1):
        for i, v in enumerate(values):
            for test in ("mass=1", "mass=2"):
                rows.append(
                    {"env_id": env_id, "train": train, "trial": trial, "test": test,
                     "metric": metric, "value": v, "episode": i + 1,
                     "env_step": (i + 1) * every, "step": (i + 1) * every}
                )  # fmt: skip
    return pd.DataFrame(rows)


def test_plateau_is_where_the_smoothed_curve_stays_near_the_late_level():
    rising = [0.0, 0.2, 0.5, 0.9, 1.0, 0.9, 1.0, 1.0, 0.9, 1.0]
    flat = [0.0] * 10
    frame = pd.concat(
        [
            _frame("rgsc/Pendulum-v0", "mass=2", "success", rising),
            _frame("rgsc/Pendulum-v0", "mass=10", "success", flat),
        ]
    )
    table = budgets.plateau_table(frame).set_index("train")
    light = table.loc["mass=2"]
    assert light["level"] == pytest.approx(0.96)  # mean of the second half (steps > 500)
    # trailing 3-checkpoint mean: 0.53 at step 400, 0.80 at 500, 0.93 at 600 (≥ 0.86)
    assert light["plateau_step"] == 600 and light["learns"]
    heavy = table.loc["mass=10"]
    assert not heavy["learns"] and heavy["level"] == 0.0


def test_plateau_of_an_error_curve_counts_downwards():
    falling = [0.6, 0.4, 0.3, 0.2, 0.2, 0.25, 0.2, 0.2]
    table = budgets.plateau_table(_frame("rgsc/BallPush-v0", "mass=2", "error", falling))
    row = table.iloc[0]
    assert row["level"] == pytest.approx(0.2125) and row["learns"]
    # smoothed: 0.6, 0.5, 0.433, 0.3, 0.233, ...: within 0.1 above the level from step 400
    assert row["plateau_step"] == 400


def _empty_paper_ctx(tmp_path) -> ReportContext:
    """The paper profile's report context over an empty store in ``tmp_path``."""
    return ReportContext.create(
        "paper", runs_dir=str(tmp_path / "empty"), results_dir=str(tmp_path / "r"),
        figures_dir=str(tmp_path / "f"),
    )  # fmt: skip


def test_suggested_budget_is_a_margin_over_the_slowest_learning_setting(tmp_path):
    ctx = _empty_paper_ctx(tmp_path)
    plateau = pd.DataFrame(
        [
            {"env_id": "rgsc/Pendulum-v0", "plateau_step": 30_000, "learns": True},
            {"env_id": "rgsc/Pendulum-v0", "plateau_step": 60_000, "learns": True},
            {"env_id": "rgsc/PymunkPendulum-v0", "plateau_step": 150_000, "learns": True},
            {"env_id": "rgsc/PymunkPendulum-v0", "plateau_step": 0, "learns": False},
            {"env_id": "rgsc/BallPush-v0", "plateau_step": 0, "learns": False},
            {"env_id": "rgsc/CartPoleContinuous-v0", "plateau_step": 21_000, "learns": True},
        ]
    )
    table = budgets.suggested_budgets(plateau, ctx).set_index("env_id")
    s = table["suggested"]
    # 1.5 × 60k steps = 300 episodes of 300 steps (the 800-episode study checks twice that);
    # 1.5 × 150k = 750, more than half the study
    assert s["rgsc/Pendulum-v0"] == 300 and table.loc["rgsc/Pendulum-v0", "twice_checked"]
    assert s["rgsc/PymunkPendulum-v0"] == 750
    assert not table.loc["rgsc/PymunkPendulum-v0", "twice_checked"]
    assert pd.isna(s["rgsc/BallPush-v0"])  # nothing learns: no rule applies
    assert s["rgsc/CartPoleContinuous-v0"] == 40_000  # 31.5k steps, up to whole 10k
    # within paper's cap (320k cart-pole steps) the rule's budget is taken; no other env has one
    assert table["settles_within_cap"].tolist() == [True, True, False, True]
    assert table.loc["rgsc/CartPoleContinuous-v0", "budget"] == 40_000
    assert table["cap"].isna().tolist() == [True, True, True, False]


def test_a_rule_asking_more_than_the_cap_or_the_study_keeps_the_cap_and_says_so(tmp_path):
    ctx = _empty_paper_ctx(tmp_path)
    plateau = pd.DataFrame(
        [{"env_id": "rgsc/CartPoleContinuous-v0", "plateau_step": 600_000, "learns": True}]
    )
    row = (
        budgets.suggested_budgets(plateau, ctx)
        .set_index("env_id")
        .loc["rgsc/CartPoleContinuous-v0"]
    )
    cap = PROFILES["paper"].budget_cap["rgsc/CartPoleContinuous-v0"]
    assert row["suggested"] == 900_000 and row["cap"] == cap
    assert row["budget"] == cap and not row["settles_within_cap"]
    # a setting that learns but leaves its level again at the study's end: no plateau step
    plateau.loc[0, "plateau_step"] = None
    row = budgets.suggested_budgets(plateau, ctx).iloc[-1]
    assert pd.isna(row["suggested"]) and not row["settles_in_study"]
    assert row["budget"] == cap and not row["settles_within_cap"]


@pytest.mark.slow
def test_the_study_runs_and_reads_back(tmp_path):
    """The smoke study (tiny budgets) trains, and every read-back function takes its records:
    step-spaced checkpoints get their nominal step, and the cost table prices every
    experiment of the profile."""
    ctx = ReportContext.create(
        "smoke",
        runs_dir=str(tmp_path / "runs"),
        results_dir=str(tmp_path / "res"),
        figures_dir=str(tmp_path / "fig"),
    )
    study = budget_specs("smoke")
    assert run_sweep(study, store=ctx.store, progress=False, workers=2).ok
    ctx.store.refresh()  # the sweep's workers wrote the runs: the context has not seen them
    frame = budgets.budget_frame(ctx)
    assert set(frame["env_id"]) == {s.env_id for s in study}
    cart = frame[frame["env_id"] == "rgsc/CartPoleContinuous-v0"]
    assert set(cart["step"]) == {100, 200} and (cart["env_step"] >= cart["step"]).all()
    plateau = budgets.plateau_table(frame)
    assert len(plateau) == 8 and set(plateau["seeds"]) == {2}
    assert len(budgets.suggested_budgets(plateau, ctx)) == 4
    cost = budgets.cost_table(ctx)
    assert (cost["worker_h"] > 0).all()
    assert cost["what"].iloc[-1] == "profile (each run once)"
    budget_figures.budget_figure(ctx, frame)
    budget_figures.budget_mean_figure(ctx, frame)
    assert (tmp_path / "fig" / "budgets.png").stat().st_size > 0


def test_the_paper_profile_uses_the_budgets_its_committed_study_gives(tmp_path):
    """The paper budgets are read off the committed study records by the documented rule; a
    change to either the rule or the profile shows here."""
    from rgsc.paths import DATA

    ctx = ReportContext.create(
        "paper", runs_dir=str(DATA / "runs" / "paper"), results_dir=str(tmp_path / "r"),
        figures_dir=str(tmp_path / "f"),
    )  # fmt: skip
    prof = PROFILES["paper"]
    active = [s for p in budgets.active_probes(ctx) for s in probe_specs(p, prof)]
    if not {s.hash for s in active} <= ctx.store.done_hashes():
        pytest.skip("the committed budget study is incomplete")
    table = budgets.suggested_budgets(budgets.plateau_table(budgets.budget_frame(ctx)), ctx)
    assert (table["learning_settings"] > 0).all()  # every env has a setting that learns
    assert (table["budget"] == table["profile"]).all(), table.to_string()


def test_a_longer_probe_supersedes_a_shorter_one_once_all_its_runs_are_done(tmp_path, monkeypatch):
    smoke = PROFILES["smoke"]
    first = smoke.budget_study[0]
    longer = dataclasses.replace(first, budget_episodes=2 * first.budget_episodes)
    prof = dataclasses.replace(smoke, budget_study=(first, *smoke.budget_study[1:], longer))
    monkeypatch.setitem(PROFILES, "smoke", prof)
    ctx = ReportContext.create(
        "smoke", runs_dir=str(tmp_path / "s"), results_dir=str(tmp_path / "r"),
        figures_dir=str(tmp_path / "f"),
    )  # fmt: skip
    assert len(budget_specs("smoke")) == len(budget_specs(smoke)) + len(probe_specs(first, prof))
    assert budgets.active_probes(ctx)[0] == first  # one probe per env, in the study's order
    assert len(budgets.active_probes(ctx)) == len(smoke.budget_study)
    runs = probe_specs(longer, prof)
    for spec in runs:
        assert budgets.active_probes(ctx)[0] == first  # not while a seed is missing
        ctx.store.begin(spec)
        atomic_write_json(ctx.store.run_dir(spec) / "timings.json", {"total_s": 1.0})
        ctx.store.finish(spec)
    assert budgets.active_probes(ctx)[0] == longer


def test_a_profile_without_a_study_reads_back_empty(tmp_path):
    """quick has no budget study: the read-back gives empty tables, not errors."""
    ctx = ReportContext.create(
        "quick", runs_dir=str(tmp_path / "empty"), results_dir=str(tmp_path / "r"),
        figures_dir=str(tmp_path / "f"),
    )  # fmt: skip
    plateau = budgets.plateau_table(budgets.budget_frame(ctx))
    assert plateau.empty and "plateau_step" in plateau
    assert budgets.suggested_budgets(plateau, ctx).empty
    assert budgets.cost_table(ctx).empty
