"""The learner check: its arms as declared, the SB3 peer's settings and records."""

from __future__ import annotations

import json

import pytest
import torch

from rgsc.agents import DDPGConfig, load_policy
from rgsc.experiments.plan import experiment_specs, learner_check_specs
from rgsc.experiments.profiles import LEARNER_ARMS, learner_arm_of
from rgsc.experiments.runner import execute
from rgsc.experiments.spec import RunSpec
from rgsc.experiments.store import RunStore


def test_its_first_arm_is_table7s_runs_and_the_others_are_new():
    t7 = {s.hash for s in experiment_specs("table7", "paper")}
    specs = learner_check_specs("paper")
    assert len(specs) == len(LEARNER_ARMS) * 2 * 6
    by_arm = {a.name: [s for s in specs if learner_arm_of(s) == a.name] for a in LEARNER_ARMS}
    assert all(s.hash in t7 for s in by_arm["rgsc_ou"])
    assert not any(s.hash in t7 for s in by_arm["sb3_ou"] + by_arm["rgsc_gaussian"])
    assert {s.learner for s in by_arm["sb3_ou"]} == {"sb3"}
    assert {s.agent for s in by_arm["rgsc_gaussian"]} == {(("noise", "gaussian"),)}


def test_the_learner_field_leaves_old_hashes_alone():
    spec = learner_check_specs("paper", "rgsc_ou")[0]
    assert "learner" not in spec.to_json_dict()
    peer = learner_check_specs("paper", "sb3_ou")[0]
    assert peer.to_json_dict()["learner"] == "sb3"
    assert RunSpec.from_json_dict(json.loads(peer.canonical_json())).hash == peer.hash


@pytest.mark.parametrize(
    "kw, message",
    [
        ({"learner": "tf"}, "unknown learner 'tf'"),
        ({"learner": "sb3", "method": "joint"}, "trains method 'fixed' only"),
    ],
)
def test_bad_learner_is_named(kw, message):
    base = dict(env_id="rgsc/CartPoleContinuous-v0", method="fixed",
                variables={"pole_mass": [0.1], "cart_mass": [5.0]}, budget_episodes=2, seed=0,
                test_settings=[{"pole_mass": 0.1, "cart_mass": 5.0}])  # fmt: skip
    if kw.get("method") == "joint":
        base["variables"] = {"pole_mass": [0.1, 1.0], "cart_mass": [5.0]}
    with pytest.raises(ValueError, match=message):
        RunSpec.make(**{**base, **kw})


def test_the_peer_refuses_settings_it_does_not_reproduce():
    from rgsc.integrations.sb3_ddpg import train_sb3_ddpg

    with pytest.raises(ValueError, match="noise='gaussian'"):
        train_sb3_ddpg("rgsc/CartPoleContinuous-v0", {}, DDPGConfig(noise="gaussian"), seed=0,
                       budget_steps=10)  # fmt: skip


def test_the_peer_records_like_an_rgsc_run_and_repeats_its_bits(tmp_path):
    pytest.importorskip("stable_baselines3")
    (spec,) = [s for s in learner_check_specs("smoke", "sb3_ou") if s.seed == 0][:1]
    weights = []
    for name in ("a", "b"):
        store = RunStore(tmp_path / name)
        execute(spec, store, save_weights=True)
        d = store.run_dir(spec)
        assert {"eval.csv", "curve.csv", "timings.json", "policy", "DONE"} <= {
            p.name for p in d.iterdir()
        }
        assert store.load_json(spec, "timings.json")["learner"] == "sb3"
        curve = store.load_curve(spec)
        assert len(curve) == spec.budget_episodes and (curve["length"] >= 1).all()
        policy = load_policy(d)
        assert policy.metadata["learner"] == "sb3" and policy(torch.zeros(4).numpy()).shape == (1,)
        weights.append(torch.cat([p.flatten() for p in policy.actor.parameters()]))
        assert (store.read_text(spec, "eval.csv")) == RunStore(tmp_path / "a").read_text(
            spec, "eval.csv"
        )
    assert torch.equal(weights[0], weights[1])


def test_the_peer_copies_sb3s_actor_exactly():
    pytest.importorskip("stable_baselines3")
    import gymnasium as gym
    import numpy as np
    from stable_baselines3 import DDPG

    from rgsc.integrations.sb3_ddpg import actor_of

    env = gym.make("rgsc/CartPoleContinuous-v0")
    model = DDPG("MlpPolicy", env, policy_kwargs={"net_arch": [16, 8]}, seed=0)
    obs = np.random.default_rng(0).normal(size=(5, 4)).astype(np.float32)
    theirs, _ = model.predict(obs, deterministic=True)
    mine = actor_of(model, env)(torch.from_numpy(obs)).detach().numpy()
    np.testing.assert_allclose(mine, theirs, rtol=1e-6, atol=1e-6)


def test_status_counts_the_learner_check_apart_from_the_total():
    from rgsc.experiments.results import status_table
    from rgsc.paths import committed_runs

    table = status_table("paper", RunStore(committed_runs("paper"))).set_index("experiment")
    assert table.index[-2:].tolist() == ["total", "learner_check"]
    assert table.loc["learner_check", "total"] == len(learner_check_specs("paper"))
    assert table.loc["learner_check", "done"] >= 12  # Table 7's runs are its first arm
    assert table.loc["total", "total"] == 309  # the paper's runs and the budget study only


def test_a_profile_without_the_check_reports_it_empty(tmp_path):
    from rgsc.reporting import ReportContext
    from rgsc.reporting.learner_check import learner_check

    ctx = ReportContext.create(
        "quick", runs_dir=str(tmp_path / "store"), results_dir=str(tmp_path / "res"),
        figures_dir=str(tmp_path / "fig"),
    )  # fmt: skip
    check = learner_check(ctx)
    assert check.total == 0 and check.summary().empty
    check.figure()
    check.save()
    assert (tmp_path / "fig" / "learner_check.png").is_file()
    assert (tmp_path / "res" / "learner_check.csv").is_file()


def test_runs_kept_without_their_actor_are_reported_without_the_actors_numbers(tmp_path):
    """Smoke's Table 7 runs trained before a profile kept actors: the check still reports."""
    from rgsc.reporting import ReportContext
    from rgsc.reporting.learner_check import learner_check

    store = RunStore(tmp_path / "store")
    (spec,) = [s for s in learner_check_specs("smoke", "rgsc_ou") if s.seed == 0][:1]
    execute(spec, store, save_weights=False)
    ctx = ReportContext.create(
        "smoke", runs_dir=str(tmp_path / "store"), results_dir=str(tmp_path / "res"),
        figures_dir=str(tmp_path / "fig"),
    )  # fmt: skip
    check = learner_check(ctx)
    row = check.runs.set_index("hash").loc[spec.hash]
    assert row["done"] and 0 <= row["success"] <= 1 and row["tail_median_length"] >= 1
    assert row[["dead", "saturated_fraction", "survived"]].isna().all()
    summary = check.summary()
    (s,) = summary[(summary["arm"] == "rgsc_ou") & (summary["train"] == spec.train_label)].to_dict(
        "records"
    )
    assert s["runs"] == "1 of 1" and s["dead"] != s["dead"]  # NaN: not known, not 0
    check.figure()
    check.save()


def _runs(dead: dict[tuple[str, str], list[bool | None]]):
    """A learner-check run frame: per (arm, train), one row per seed; None is unfinished."""
    import pandas as pd

    rows = [{"arm": arm, "train": train, "seed": k, "done": d is not None, "dead": d}
            for (arm, train), flags in dead.items() for k, d in enumerate(flags)]  # fmt: skip
    frame = pd.DataFrame(rows)
    frame["dead"] = frame["dead"].astype(object)
    return frame


def test_the_declared_reading_of_dead_counts():
    from rgsc.reporting.learner_check import fisher_more_dead, reading, verdicts

    # 4 of 6 against 0 of 6: p = C(6,4)/C(12,4) = 15/495
    assert fisher_more_dead(4, 6, 0, 6) == pytest.approx(15 / 495)
    hard, easy = "hard", "easy"
    runs = _runs({
        ("rgsc_ou", hard): [True] * 4 + [False] * 2, ("rgsc_ou", easy): [False] * 6,
        ("sb3_ou", hard): [False] * 6, ("sb3_ou", easy): [False] * 6,
        ("rgsc_gaussian", hard): [True] + [False] * 5, ("rgsc_gaussian", easy): [False] * 6,
    })  # fmt: skip
    read = reading(runs).set_index(["train", "other"])
    assert read.loc[(hard, "sb3_ou"), "outcome"] == "base dies more"
    assert read.loc[(hard, "rgsc_gaussian"), "outcome"] == "fewer, not significant"
    assert read.loc[(easy, "sb3_ou"), "outcome"] == "as often"
    assert verdicts(reading(runs)) == {
        "sb3_ou": "only rgsc's DDPG dies",
        "rgsc_gaussian": "does not remove the dead runs",
    }
    # an unfinished run keeps its comparison open, on that setting and overall
    runs.loc[(runs["arm"] == "sb3_ou") & (runs["seed"] == 5), ["done", "dead"]] = [False, None]
    assert verdicts(reading(runs))["sb3_ou"] == "not yet"
    # the peer dying as often on every setting reads as DDPG on the task
    runs.loc[runs["arm"] == "sb3_ou", ["done", "dead"]] = [True, False]
    runs.loc[(runs["arm"] == "sb3_ou") & (runs["seed"] < 4) & (runs["train"] == hard), "dead"] = (
        True
    )
    assert verdicts(reading(runs))["sb3_ou"] == "DDPG dies on this task"
    runs.loc[runs["arm"] == "rgsc_gaussian", "dead"] = False
    assert verdicts(reading(runs))["rgsc_gaussian"] == "removes the dead runs"


def test_the_reading_says_when_the_runs_to_come_cannot_change_the_verdict():
    from rgsc.reporting.learner_check import reading, verdicts

    hard, easy = "hard", "easy"
    # the committed check's state: the peer 1 of 4 dead where rgsc_ou has 4 of 6, and none
    # finished on the easy setting: however its 8 runs end, 4 of 6 against at most 3 of 6
    # is never significant, so the rule can only read "inconclusive"
    runs = _runs({
        ("rgsc_ou", hard): [True] * 4 + [False] * 2, ("rgsc_ou", easy): [False] * 6,
        ("sb3_ou", hard): [False, False, True, False, None, None], ("sb3_ou", easy): [None] * 6,
        ("rgsc_gaussian", hard): [True] + [False] * 5, ("rgsc_gaussian", easy): [False] * 6,
    })  # fmt: skip
    read = reading(runs)
    assert verdicts(read)["sb3_ou"] == "not yet"
    settled = read.groupby("other")["settled"].first()
    assert settled["sb3_ou"] == "inconclusive"
    assert settled["rgsc_gaussian"] == verdicts(read)["rgsc_gaussian"]
    # with none of the peer's hard runs in yet, 0 of 6 dead could still read "only rgsc's
    # DDPG dies" and 6 of 6 "DDPG dies on this task": open
    runs.loc[(runs["arm"] == "sb3_ou") & (runs["train"] == hard), ["done", "dead"]] = [False, None]
    assert set(reading(runs)["settled"][lambda s: reading(runs)["other"] == "sb3_ou"]) == {""}


def test_results_page_shows_the_check_as_a_table_and_its_reading():
    import pandas as pd

    from rgsc.reporting.learner_check import reading
    from rgsc.reporting.results_tables import learner_check_table, learner_reading_parts

    hard = "cart_mass=5,pole_mass=0.1"
    summary = pd.DataFrame([
        {"arm": "rgsc_ou", "train": hard, "runs": "6 of 6", "dead": 4.0, "success": 0.0,
         "ci_low": 0.0, "ci_high": 0.0, "survived": 0.1, "ends_track": 0.25, "ends_pole": 0.65,
         "late_pass": 0.25},
        {"arm": "sb3_ou", "train": hard, "runs": "0 of 6", "dead": None, "success": None,
         "ci_low": None, "ci_high": None, "survived": None, "ends_track": None,
         "ends_pole": None, "late_pass": None},
    ])  # fmt: skip
    table = learner_check_table(summary)
    assert table.startswith(
        "| arm | (pole, cart) | runs | dead | success | 95% interval "
        "| test episodes: survive / track / pole | late pass |"
    )
    row = "| rgsc_ou | (0.1,5) | 6 | 4 | 0.00 | [0.00, 0.00] | 0.10 / 0.25 / 0.65 | 0.25 |"
    assert row in table
    assert "| sb3_ou | (0.1,5) | 0 of 6 | – | – |  | – | – |" in table
    assert learner_check_table(summary.iloc[:0]) == ""  # quick: no check, no block
    runs = _runs({("rgsc_ou", hard): [True] * 4 + [False] * 2, ("sb3_ou", hard): [False] * 6})
    (line,) = learner_reading_parts(reading(runs)[lambda r: r["other"] == "sb3_ou"])
    assert line == (
        "sb3_ou: **only rgsc's DDPG dies**. (0.1,5): rgsc_ou 4 of 6 dead, sb3_ou 0 of 6, p = 0.030"
    )
    runs = _runs({("rgsc_ou", hard): [True] * 4 + [False] * 2,
                  ("sb3_ou", hard): [False, True, False, False, None, None]})  # fmt: skip
    (line,) = learner_reading_parts(reading(runs)[lambda r: r["other"] == "sb3_ou"])
    assert line.startswith(
        "sb3_ou: **not yet**; **inconclusive** whatever the runs still to come give. (0.1,5): "
    )


def _learner_block(learner: dict) -> str:
    """RESULTS.md's learner-check block alone, rendered from ``learner``."""
    from rgsc.reporting import results_page

    env = results_page._template().environment
    return env.get_template("learner_check.md.j2").render(group={"learner": learner})


@pytest.mark.parametrize(
    ("flags", "says"),
    [
        # 4 of 6 against 1 of 6 (p = 0.121): the peer dies too, less often, not significantly
        (
            [True] + [False] * 5,
            "The check cannot say whose the dead runs are. Stable-Baselines3's"
            " DDPG, set up as rgsc's, dies on this task too (1 run, ",
        ),
        (
            [True] * 4 + [False] * 2,
            "Stable-Baselines3's DDPG, set up as rgsc's, dies at least "
            "as often on every setting: the dead runs are DDPG's",
        ),
        ([False] * 6, "Only rgsc's DDPG dies more often than the peer"),
        ([True, False, False, False, None, None], None),  # not yet: no meaning is drawn
    ],
)
def test_results_page_says_what_the_peer_reading_means_for_the_tables(flags, says):
    from rgsc.reporting.learner_check import reading
    from rgsc.reporting.results_tables import learner_peer

    hard = "cart_mass=5,pole_mass=0.1"
    runs = _runs({("rgsc_ou", hard): [True] * 4 + [False] * 2, ("sb3_ou", hard): flags})
    peer = learner_peer(reading(runs))
    text = _learner_block({"table": "| t |", "reading": [], "peer": peer, "flips": None})
    head = "**What this means for Tables 4 and 7.** "
    if says is None:
        assert peer["verdict"] == "not yet" and head not in text
    else:
        assert head + says in text
        assert text.count(head) == 1
    assert _learner_block({"table": "", "reading": [], "peer": peer, "flips": None}) == ""


def test_results_page_says_so_when_each_learner_dies_more_on_one_setting():
    from rgsc.reporting.learner_check import reading
    from rgsc.reporting.results_tables import learner_peer

    four, none = [True] * 4 + [False] * 2, [False] * 6
    runs = _runs({("rgsc_ou", "hard"): four, ("rgsc_ou", "easy"): none,
                  ("sb3_ou", "hard"): none, ("sb3_ou", "easy"): four})  # fmt: skip
    peer = learner_peer(reading(runs))
    assert peer == {"verdict": "inconclusive", "dead": 4, "fewer": False}
    text = _learner_block({"table": "| t |", "reading": [], "peer": peer, "flips": None})
    assert "neither learner dies more often than the other on every setting" in text


def test_results_page_counts_live_runs_whose_final_actor_fails():
    import pandas as pd

    from rgsc.reporting.results_tables import learner_flips

    rows = [  # arm, done, dead, own_success, late_pass
        ("rgsc_ou", True, True, 0.0, 0.0),  # dead: not a flip
        ("rgsc_ou", True, False, 0.0, 0.75),
        ("rgsc_ou", True, False, 1.0, 0.5),  # passes at the end
        ("sb3_ou", True, False, 0.0, 0.25),
        ("sb3_ou", True, None, 0.0, 0.9),  # kept without its actor: neither
        ("sb3_ou", False, None, None, None),  # unfinished
    ]
    cols = ["arm", "done", "dead", "own_success", "late_pass"]
    runs = pd.DataFrame(rows, columns=cols).astype({"dead": object})
    flips = learner_flips(runs)
    assert flips == {"n": 2, "alive": 3, "per_arm": "rgsc_ou 1, sb3_ou 1", "late_pass": "0.50",
                     "late_min": "0.25"}  # fmt: skip
    text = _learner_block({"table": "| t |", "reading": [], "peer": None, "flips": flips})
    assert "2 of 3 live runs (rgsc_ou 1, sb3_ou 1) end with a final actor that fails" in text
    assert "at 0.50 of their second-half checkpoints on average (the lowest, 0.25)" in text
    assert learner_flips(runs[runs["own_success"] != 0]) is None
    # beside the peer's meaning, each is a paragraph of its own
    peer = {"verdict": "inconclusive", "dead": 1, "fewer": True}
    text = _learner_block({"table": "| t |", "reading": [], "peer": peer, "flips": flips})
    assert "dead-run counts above.\n\n2 of 3 live runs" in text
