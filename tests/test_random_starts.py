"""The pendulum ceiling under random start states (rgsc.controllers.random_starts) and its
cache for the reports (rgsc.reporting.random_ceiling)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

import rgsc  # noqa: F401  (registers the envs)
from rgsc.controllers import make_controller
from rgsc.controllers.bound import bound_for_states, eval_start_states
from rgsc.controllers.random_starts import (
    CEILING_COLUMNS,
    START_COLUMNS,
    draw_ceiling,
    random_start_ceiling,
    start_scores,
    wilson_interval,
)
from rgsc.evaluation import eval_seeds, pendulum_success
from rgsc.reporting import ReportContext
from rgsc.reporting import random_ceiling as rc
from tests.synthetic_store import fabricate_fixed_ceiling, fabricate_start_scores

PEND = "rgsc/Pendulum-v0"
PYM = "rgsc/PymunkPendulum-v0"


# --------------------------------------------------------------------------- per start
@pytest.fixture(scope="module")
def protocol_scores() -> dict[float, pd.DataFrame]:
    """Start scores on the protocol's own 6 starts (offset 0), at masses 5 and 8."""
    return {m: start_scores(PEND, m, 6, offset=0) for m in (5.0, 8.0)}


def test_offset_zero_is_the_protocol(protocol_scores):
    for m, s in protocol_scores.items():
        assert list(s.columns) == START_COLUMNS
        assert list(s["seed"]) == eval_seeds(6)
        assert np.array_equal(s[["theta", "theta_dot"]].to_numpy(), eval_start_states(6))
        ref = pendulum_success(make_controller(PEND, {"mass": m}), [m], "gym")
        assert np.allclose(s["controller_dev_deg"], ref.max_deviation_deg[0])
        # one draw of exactly these starts is the fixed-start ceiling
        met = s["controller_dev_deg"].mean() < 15.0
        assert met == ref.success[m] == (m == 5.0)


def test_the_bound_brackets_the_controller(protocol_scores):
    for s in protocol_scores.values():
        lo, hi = s["bound_dev_deg"].to_numpy(), s["controller_dev_deg"].to_numpy()
        assert np.all(lo >= 0) and np.all(lo <= hi + 1e-9)
        assert np.all(lo[hi < 15.0] == 0.0)  # not computed where the controller succeeds
    # at mass 8 the bottom starts are excluded, as the fixed-start bound says
    assert protocol_scores[8.0]["bound_dev_deg"].mean() >= 15.0


def test_the_bound_shortcut_changes_no_deviation():
    """``max_steps`` = the window's first step gives the default bound's deviations."""
    states = eval_start_states(6)
    for m in (6.0, 10.0):
        full = bound_for_states(states, m).min_window_deviation_deg
        short = bound_for_states(states, m, max_steps=201).min_window_deviation_deg
        assert np.allclose(full, short, atol=1e-9), m


def test_random_starts_are_the_envs_reset_draws():
    s = start_scores(PEND, 2.0, 40)
    assert s["seed"].min() > max(eval_seeds(50))  # disjoint from every protocol's seeds
    assert np.all(np.abs(s["theta"]) <= np.pi) and np.all(np.abs(s["theta_dot"]) <= 1.0)
    assert (s["controller_dev_deg"] < 15.0).all()  # mass 2: from anywhere
    p = start_scores(PYM, 2.0, 3)
    assert p["bound_dev_deg"].isna().all()  # pymunk: no bound


def test_bad_arguments_name_the_value():
    with pytest.raises(ValueError, match="CartPole"):
        start_scores("rgsc/CartPoleContinuous-v0", 1.0, 3)
    with pytest.raises(ValueError, match="-1"):
        start_scores(PEND, -1.0, 3)
    with pytest.raises(ValueError, match="n_starts"):
        start_scores(PEND, 1.0, 0)


# --------------------------------------------------------------------------- per draw
def _scores(ctrl, bound, mass=6.0) -> pd.DataFrame:
    n = len(ctrl)
    return pd.DataFrame(
        {
            "mass": mass,
            "seed": np.arange(n),
            "theta": 0.0,
            "theta_dot": 0.0,
            "controller_dev_deg": ctrl,
            "bound_dev_deg": bound,
        }
    )


def test_draws_met_excluded_and_undecided():
    # every start met, or every start excluded
    assert draw_ceiling(_scores([0.0] * 10, [0.0] * 10))["p_met"] == 1.0
    r = draw_ceiling(_scores([180.0] * 10, [170.0] * 10))
    assert r["p_met"] == 0.0 and r["p_not_excluded"] == 0.0 and r["n_undecided"] == 0
    # the controller fails, the bound cannot exclude: undecided, never 0 or 1
    r = draw_ceiling(_scores([180.0] * 10, [0.0] * 10))
    assert r["n_undecided"] == r["n_draws"] and r["p_met"] == 0.0 and r["p_not_excluded"] == 1.0
    assert r["ci_low"] == 0.0 and r["ci_high"] == 1.0
    # half the starts hopeless: a draw of 1 is met half the time, a draw of 6 once in 64
    half = _scores([0.0] * 50 + [180.0] * 50, [0.0] * 50 + [170.0] * 50)
    r1, r6 = draw_ceiling(half, 1), draw_ceiling(half, 6)
    assert abs(r1["p_met"] - 0.5) < 0.02 and r1["n_undecided"] == 0
    assert abs(r6["p_met"] - 1 / 64) < 0.005 and r6["n_undecided"] == 0
    assert r6["ci_low"] <= r6["p_met"] <= r6["p_not_excluded"] <= r6["ci_high"]
    assert r6["p_start"] == 0.5 and r6["p_start_low"] < 0.5 < r6["p_start_high"]
    assert draw_ceiling(half, 6) == r6  # seeded
    # pymunk (no bound): nothing excluded
    assert draw_ceiling(_scores([180.0] * 4, [np.nan] * 4))["p_not_excluded"] == 1.0


def test_draw_arguments():
    with pytest.raises(ValueError, match="n_episodes"):
        draw_ceiling(_scores([0.0], [0.0]), 0)
    mixed = pd.concat([_scores([0.0], [0.0], 1.0), _scores([0.0], [0.0], 2.0)])
    with pytest.raises(ValueError, match="masses"):
        draw_ceiling(mixed)
    with pytest.raises(ValueError, match="no start scores"):
        draw_ceiling(_scores([], []))


def test_wilson_interval():
    lo, hi = wilson_interval(5, 10)
    assert np.isclose(lo, 0.2366, atol=1e-4) and np.isclose(hi, 0.7634, atol=1e-4)
    assert wilson_interval(0, 20)[0] == 0.0 and wilson_interval(20, 20)[1] == 1.0
    with pytest.raises(ValueError, match="k=3"):
        wilson_interval(3, 2)


def test_ceiling_frame_from_given_scores():
    scores = pd.concat([_scores([0.0] * 5, [0.0] * 5, m) for m in (1.0, 2.0)], ignore_index=True)
    df, back = random_start_ceiling(PEND, [1.0, 2.0], scores=scores, n_draws=100, n_boot=10)
    assert list(df.columns) == CEILING_COLUMNS and list(df["mass"]) == [1.0, 2.0]
    assert back is scores and (df["p_met"] == 1.0).all()


# --------------------------------------------------------------------------- the reports' cache
def test_the_cache_is_reused_and_recomputed_on_new_parameters(tmp_path, monkeypatch):
    calls = []

    def fake_compute(params_json: str) -> pd.DataFrame:
        calls.append(params_json)
        return fabricate_start_scores(params_json)

    monkeypatch.setattr(rc, "_compute", fake_compute)
    monkeypatch.setattr(rc, "_fixed", fabricate_fixed_ceiling)
    ctx = ReportContext.create(
        "smoke", runs_dir=str(tmp_path / "s"), results_dir=str(tmp_path / "r"),
        figures_dir=str(tmp_path / "f"),
    )  # fmt: skip
    a = rc.random_start_ceiling(ctx)
    assert list(a.columns) == rc.COLUMNS and set(a["engine"]) == {"gym", "pymunk"}
    assert len(a) == 20 and (a["n_episodes"] == 2).all()  # smoke: 2 test episodes
    first = (tmp_path / "r" / "random_start_ceiling.csv").read_bytes()
    b = rc.random_start_ceiling(ctx, "gym")
    assert len(calls) == 1  # the second call read the cache
    assert (tmp_path / "r" / "random_start_ceiling.csv").read_bytes() == first
    assert b.equals(a[a["engine"] == "gym"].reset_index(drop=True))
    meta = tmp_path / "r" / "random_starts.meta.json"
    m = json.loads(meta.read_text())
    m["parameters"]["n_starts"] += 1
    meta.write_text(json.dumps(m))
    rc.start_scores(ctx)
    assert len(calls) == 2  # other parameters: recomputed
    rc.random_start_ceiling(ctx)
    assert len(calls) == 2  # the summary's own cache still holds
    (tmp_path / "r" / "random_start_ceiling.meta.json").unlink()
    assert rc.random_start_ceiling(ctx).equals(a) and len(calls) == 2  # from the scores' cache
    with pytest.raises(ValueError, match="unity"):
        rc.random_start_ceiling(ctx, "unity")


def test_starts_per_profile():
    assert rc.n_starts("quick") == rc.n_starts("paper") == 600
    assert rc.n_starts("smoke") == rc.PLUMBING_STARTS
    with pytest.raises(ValueError, match="nope"):
        rc.n_starts("nope")
