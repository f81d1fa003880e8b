"""Experiment layer without training: spec hashing, profiles, store integrity, CLI errors."""

from __future__ import annotations

import dataclasses
import json
import warnings

import pytest

from rgsc.cli import main
from rgsc.experiments import EXPERIMENTS, PROFILES, RunSpec, RunStore, experiment_specs
from rgsc.experiments.plan import all_specs, budget_specs
from rgsc.experiments.profiles import column_of
from rgsc.experiments.spec import CurriculumSpec
from rgsc.experiments.store import CachedRunStore
from rgsc.files import atomic_write_text


def _spec(**kw) -> RunSpec:
    args = dict(
        env_id="rgsc/Pendulum-v0",
        method="fixed",
        variables={"mass": [4.0]},
        budget_episodes=10,
        seed=0,
        test_settings=[{"mass": 1.0}, {"mass": 2.0}],
    )
    args.update(kw)
    return RunSpec.make(**args)


@pytest.mark.parametrize(
    ("cpuinfo", "cpu"),
    [
        ("processor\t: 0\ncpu family\t: 25\nmodel\t\t: 17\nmodel name\t: AMD EPYC\n"
         "flags\t\t: fpu avx2 avx512f\n", "AMD EPYC, family 25 model 17"),
        ("processor\t: 0\nmodel name\t: Some CPU\nflags\t\t: fpu\n", "Some CPU"),
    ],
)  # fmt: skip
def test_machine_label_names_the_cpu_generation(monkeypatch, tmp_path, cpuinfo, cpu):
    """Records name the CPU's generation beside its model name ("model" is not read off
    "model name"); without one (not Linux, or an odd cpuinfo) the label is the older form."""
    import os
    import platform

    from rgsc import machine

    (tmp_path / "cpuinfo").write_text(cpuinfo)
    monkeypatch.setattr(machine, "CPUINFO", tmp_path / "cpuinfo")
    machine.machine_info.cache_clear()
    try:
        label = machine.machine_label()
        assert label == f"{platform.node()} ({cpu}, {os.cpu_count()} cores)"
        assert machine.names_generation(label) == ("family" in cpu)
        assert ("avx512f" in machine.cpu_flags()) == ("avx512f" in cpuinfo)
    finally:
        machine.machine_info.cache_clear()


def test_hash_is_stable_and_golden():
    a, b = _spec(), _spec()
    assert a.hash == b.hash and len(a.hash) == 16
    # Golden value: this changes only if the canonical form changes, which would orphan
    # every stored run. Update it deliberately, with a note in docs/decisions.md.
    assert a.canonical_json() == (
        '{"budget_episodes":10,"env_id":"rgsc/Pendulum-v0","eval":{"test_settings":'
        '[{"mass":1.0},{"mass":2.0}]},"method":"fixed","seed":0,"variables":{"mass":[4.0]}}'
    )


def test_default_valued_fields_do_not_enter_the_hash():
    base = _spec()
    # Explicitly passing defaults (agent and curriculum) gives the same hash ...
    from rgsc.agents import DDPGConfig

    same = _spec(agent={"actor_lr": DDPGConfig().actor_lr}, curriculum={"K": CurriculumSpec().K})
    assert same.hash == base.hash
    # ... and any real change does not.
    assert _spec(seed=1).hash != base.hash
    assert _spec(agent={"actor_lr": 1e-3}).hash != base.hash
    assert _spec(n_episodes=3).hash != base.hash


def test_json_round_trip():
    s = _spec(method="rgsc", variables={"mass": [2, 4, 6]}, curriculum={"K": 2, "eps": 0.1})
    back = RunSpec.from_json_dict(json.loads(s.canonical_json()))
    assert back == s and back.hash == s.hash
    steps = _spec(budget_episodes=0, budget_steps=60_000, eval_every_steps=10_000)
    back = RunSpec.from_json_dict(json.loads(steps.canonical_json()))
    assert back == steps and back.hash == steps.hash


def test_step_budget_is_its_own_field():
    """A budget in env steps enters the canonical JSON; an episode budget's does not change."""
    steps = _spec(budget_episodes=0, budget_steps=60_000, eval_every_steps=10_000)
    d = json.loads(steps.canonical_json())
    assert d["budget_steps"] == 60_000 and d["budget_episodes"] == 0
    assert d["eval"]["every_steps"] == 10_000
    assert "budget_steps" not in json.loads(_spec().canonical_json())


@pytest.mark.parametrize(
    "kw, needle",
    [
        ({"env_id": "rgsc/Nope-v0"}, "rgsc/Nope-v0"),
        ({"method": "magic"}, "magic"),
        ({"variables": {"masss": [1.0]}}, "masss"),
        ({"variables": {"mass": [-1.0]}}, "-1.0"),
        ({"variables": {"mass": ["heavy"]}}, "heavy"),
        ({"budget_episodes": 0}, "0"),
        ({"seed": -3}, "-3"),
        ({"method": "fixed", "variables": {"mass": [1.0, 2.0]}}, "fixed"),
        ({"agent": {"actor_lr": -1.0}}, "-1.0"),
        ({"agent": {"not_a_field": 1}}, "not_a_field"),
        ({"budget_steps": 5000}, "budget_steps=5000"),
        ({"budget_episodes": 0, "budget_steps": -1}, "-1"),
        ({"budget_episodes": 0, "budget_steps": True}, "True"),
        ({"eval_every": 2, "eval_every_steps": 100}, "not both"),
    ],
)
def test_bad_specs_name_the_value(kw, needle):
    with pytest.raises(ValueError, match=None) as e:
        _spec(**kw)
    assert needle in str(e.value)
    assert "\n" not in str(e.value)


def test_profiles_cover_every_experiment_with_the_papers_shapes():
    for prof in PROFILES:
        for name, exp in EXPERIMENTS.items():
            specs = experiment_specs(name, prof)
            # quick leaves out the η = 1 column (its committed records predate it), and its
            # two RGSC runs are Figure 1's (Figure 6 shows other runs)
            assert specs or (prof, name) in {("quick", "fig_eta1"), ("quick", "fig6")}
            assert all(s.env_id == exp.env_id or exp.kind == "methods" for s in specs)
    paper = {n: experiment_specs(n, "paper") for n in EXPERIMENTS}
    assert len(paper["table1"]) == 5 * 8  # 5 train masses × 8 trials (Table 1 caption)
    assert len(paper["table7"]) == 12 * 6
    t3 = [s for s in paper["table3"] if s.method != "fixed"]
    assert sorted({s.method for s in t3}) == ["joint", "per", "rgsc", "td"]
    columns = [column_of(s) for s in t3]
    assert columns.count("rgsc") == 14 and columns.count("td") == 13
    # the algorithm as printed (eq. 2 without a step size: η = 1), 14 trials beside it
    assert columns.count("rgsc_eta1") == 14
    assert {s.curriculum.eta for s in t3 if column_of(s) == "rgsc_eta1"} == {1.0}
    assert {s.curriculum.eta for s in t3 if column_of(s) == "rgsc"} == {None}
    assert [column_of(s) for s in paper["fig_eta1"]] == ["rgsc_eta1"] * 4
    # Figure 6 shows RGSC runs Figure 1 does not
    assert [s.seed for s in paper["fig1"]] == [0, 1]
    assert [s.seed for s in paper["fig6"]] == [2, 3, 4, 5, 6, 7]
    assert len(all_specs("paper")) == 265 + 14 + 6  # + the K ablation's K = 1 runs
    assert all(dict(s.agent).get("prioritized") for s in t3 if s.method == "per")
    # Table 4's bandit: cart-pole's ε, β (Appendix B) and both variables.
    t4 = [s for s in paper["table4"] if s.method == "rgsc"]
    assert t4[0].curriculum.eps == 0.2 and len(t4[0].variables) == 2
    # shared runs are not duplicated
    hashes = [s.hash for s in all_specs("smoke")]
    assert len(hashes) == len(set(hashes))


@pytest.mark.parametrize(
    ("profile", "k", "k3_trials", "k1_trials", "total"),
    [("smoke", 2, 1, 1, 40), ("quick", 3, 2, 2, 74), ("paper", 3, 14, 6, 285)],
)
def test_k_ablation_adds_only_its_k1_runs(profile, k, k3_trials, k1_trials, total):
    """The ablation's profile-K column is Table 3's RGSC runs (the same hashes); its K = 1
    column is new runs, seeds 0.., that differ from them in K alone, and come last."""
    specs = experiment_specs("ablation_k", profile)
    by_column: dict[str, list[RunSpec]] = {}
    for s in specs:
        by_column.setdefault(column_of(s), []).append(s)
    assert sorted(by_column) == ["fixed", "rgsc", "rgsc_k1"]  # the grid gives the oracle
    base, k1 = by_column["rgsc"], by_column["rgsc_k1"]
    assert len(base) == k3_trials and len(k1) == k1_trials
    assert {s.curriculum.K for s in base} == {k} and {s.curriculum.K for s in k1} == {1}
    assert [s.seed for s in k1] == list(range(k1_trials))
    table3 = experiment_specs("table3", profile)
    assert {s.hash for s in base} <= {s.hash for s in table3 if column_of(s) == "rgsc"}
    assert {column_of(s) for s in table3} <= {"fixed", "joint", "per", "td", "rgsc", "rgsc_eta1"}
    for a, b in zip(base, k1, strict=False):  # the same run but for K
        assert dataclasses.replace(a, curriculum=b.curriculum) == b
    everything = all_specs(profile)
    assert len(everything) == total
    assert everything[-k1_trials:] == k1  # `rgsc run all` trains them after the paper's runs


def test_budget_study_trains_light_and_heavy_settings_past_the_budget():
    study = budget_specs("paper")
    # 4 envs × (light, heavy) × 2 seeds, and cart-pole's two longer probes of the same settings
    assert len(study) == 4 * 2 * 2 + 2 * 2 * 2
    by_env: dict[str, list[RunSpec]] = {}
    for s in study:
        by_env.setdefault(s.env_id, []).append(s)
        assert s.method == "fixed" and s.seed in (0, 1)
    prof = PROFILES["paper"]
    for env_id, specs in by_env.items():
        grid = next(e for e in EXPERIMENTS.values() if e.env_id == env_id and e.kind == "grid")
        assert all(s.test_settings == grid.test_settings for s in specs)
        # Counted in the profile's unit, with checkpoints. (How far past the chosen budget
        # each env's study reaches is reported, not assumed: docs/decisions.md, "Budgets".)
        if env_id in prof.budget_steps:  # cart-pole: counted in env steps
            assert all(s.budget_episodes == 0 and s.eval.every_steps > 0 for s in specs)
        else:
            assert all(s.budget_steps == 0 and s.eval.every_episodes > 0 for s in specs)
    assert (
        by_env["rgsc/Pendulum-v0"][0].budget_episodes
        >= 2 * prof.budget_episodes["rgsc/Pendulum-v0"]
    )
    cartpole = "rgsc/CartPoleContinuous-v0"
    assert max(s.budget_steps for s in by_env[cartpole]) >= 2 * prof.budget_steps[cartpole]
    # the study is not part of `rgsc run all`, and quick has none
    assert not {s.hash for s in study} & {s.hash for s in all_specs("paper")}
    assert budget_specs("quick") == []


def _fake_run(store: RunStore, spec: RunSpec) -> None:
    d = store.begin(spec)
    atomic_write_text(d / "eval.csv", "method,metric,value\nfixed,success,1.0\n")
    atomic_write_text(d / "timings.json", '{"total_s": 1.0}')
    store.finish(spec)


def test_status_estimates_missing_runs_from_finished_runs_like_them():
    """`rgsc status`'s hours_left: a missing run costs the median finished run of the same
    method and budget (any method where its own has none), and is blank where none is like
    it: an estimate never borrows from another budget."""
    from rgsc.experiments.results import _cost_estimates, _status_row

    rgsc = {"method": "rgsc", "variables": {"mass": [1.0, 10.0]}}
    done = [(_spec(variables={"mass": [m]}, seed=i), 3600.0 * (i + 1))
            for i, m in enumerate((2.0, 4.0, 6.0))]  # fmt: skip
    estimate = _cost_estimates(done)
    assert estimate(_spec(variables={"mass": [8.0]}, seed=3)) == 7200.0
    assert estimate(_spec(**rgsc, seed=5)) == 7200.0  # no RGSC run yet: any method
    assert estimate(_spec(budget_episodes=20)) is None
    with_rgsc = _cost_estimates([*done, (_spec(**rgsc, seed=0), 100.0)])
    assert with_rgsc(_spec(**rgsc, seed=5)) == 100.0
    missing = [_spec(variables={"mass": [8.0]}, seed=3), _spec(**rgsc, seed=5)]
    specs = [s for s, _ in done] + missing
    row = _status_row("t", "title", specs, {s.hash: t for s, t in done}, with_rgsc)
    assert (row["done"], row["total"], row["hours"]) == (3, 5, 6.0)
    assert row["hours_left"] == round((7200 + 100) / 3600, 3)
    row = _status_row("t", "title", [*specs, _spec(budget_episodes=20)],
                      {s.hash: t for s, t in done}, with_rgsc)  # fmt: skip
    assert row["hours_left"] != row["hours_left"]  # NaN: one missing run has nothing like it


def test_store_detects_partial_and_corrupted_runs(tmp_path):
    store = RunStore(tmp_path)
    spec = _spec()
    assert not store.is_done(spec)
    _fake_run(store, spec)
    assert store.is_done(spec) and store.done_hashes() == {spec.hash}
    # an unrelated file and folder are ignored
    (tmp_path / "notes.txt").write_text("hello")
    (tmp_path / "junk").mkdir()
    assert store.done_hashes() == {spec.hash}
    # truncation -> corrupted, with a warning
    eval_csv = store.run_dir(spec) / "eval.csv"
    eval_csv.write_text(eval_csv.read_text()[:10])
    with pytest.warns(UserWarning, match="corrupted"):
        assert not store.is_done(spec)
    # a missing marker -> partial
    _fake_run(store, spec)
    (store.run_dir(spec) / "DONE").unlink()
    with pytest.warns(UserWarning, match="partial"):
        assert not store.is_done(spec)
    # a broken marker
    _fake_run(store, spec)
    (store.run_dir(spec) / "DONE").write_text("{not json")
    with pytest.warns(UserWarning, match="marker"):
        assert not store.is_done(spec)


def test_finished_runs_are_listed_from_their_markers_and_verify_reads_every_file(tmp_path):
    """Listing the finished runs reads markers, not files: a run still being written (no
    marker yet) is never listed, nor one whose marker names a file that is gone. A file
    changed after its run finished shows to ``verify`` and to a sweep (``is_done``)."""
    store = RunStore(tmp_path)
    good, bad, half = _spec(seed=0), _spec(seed=1), _spec(seed=2)
    _fake_run(store, good)
    _fake_run(store, bad)
    store.begin(half)  # another process is writing this one
    (store.run_dir(bad) / "eval.csv").write_text("method,metric,value\nfixed,success,0.0\n")
    assert store.done_hashes() == {good.hash, bad.hash}
    assert not store.is_done(bad, warn=False)
    found = store.verify()
    assert (found.good, found.ok) == (1, False)
    assert found.bad == {bad.hash: "corrupted (eval.csv does not match its checksum)"}
    assert found.unfinished == {half.hash: "partial (no completion marker)"}
    (store.run_dir(good) / "timings.json").unlink()
    assert store.done_hashes() == {bad.hash}
    assert RunStore(tmp_path / "none").verify().ok  # an empty store has no bad record


def test_a_cached_store_lists_once_and_hands_each_caller_its_own_frame(tmp_path):
    """A report's store: one set of finished runs until refreshed (a run another process
    finishes meanwhile waits for the next report), its own writes seen at once, and every
    caller gets a frame of its own to add columns to."""
    store = CachedRunStore(tmp_path)
    a, b = _spec(seed=0), _spec(seed=1)
    _fake_run(store, a)
    assert store.done_hashes() == {a.hash}
    _fake_run(RunStore(tmp_path), b)  # a sweep beside the report
    assert store.done_hashes() == {a.hash}
    first = store.load_eval(a)
    first["method"] = "changed"
    assert store.load_eval(a)["method"].tolist() == ["fixed"]
    store.refresh()
    assert store.done_hashes() == {a.hash, b.hash}


def test_a_cached_store_derives_a_value_once_until_refreshed(tmp_path):
    store = CachedRunStore(tmp_path)
    made = []
    for _ in range(3):
        assert store.memo(("k", 1), lambda: made.append(1) or len(made)) == 1
    assert store.memo("other", lambda: "x") == "x" and len(made) == 1
    store.refresh()
    assert store.memo(("k", 1), lambda: made.append(1) or len(made)) == 2


def test_cli_verify_names_each_bad_record_and_passes_a_good_store(tmp_path, capsys):
    store = RunStore(tmp_path / "runs")
    good, bad = _spec(seed=0), _spec(seed=1)
    _fake_run(store, good)
    _fake_run(store, bad)
    argv = ["verify", "--runs-dir", str(store.root)]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[-1].startswith("verify: 2 record(s) intact, 0 bad")
    (store.run_dir(bad) / "timings.json").write_text("{}")
    assert main(argv) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[0] == f"bad record {bad.hash}: corrupted (timings.json does not match its checksum)"
    assert out[-1].startswith("verify: 1 record(s) intact, 1 bad")
    (tmp_path / "file").write_text("not a store")
    assert main(["verify", "--runs-dir", str(tmp_path / "file")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is a file, not a folder" in err


def test_claim_is_exclusive(tmp_path):
    store = RunStore(tmp_path)
    spec = _spec()
    with store.claim(spec) as first:
        assert first
        with store.claim(spec) as second:  # a second open file description: flock conflicts
            assert not second
    with store.claim(spec) as again:
        assert again


def test_atomic_write_leaves_no_temp_files(tmp_path):
    p = tmp_path / "a" / "b.json"
    atomic_write_text(p, "x")
    atomic_write_text(p, "y")
    assert p.read_text() == "y"
    assert [q.name for q in p.parent.iterdir()] == ["b.json"]


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["run", "table99", "--profile", "smoke"], "table99"),
        (["run", "table1", "--profile", "huge"], "huge"),
        (["run", "table1", "--profile", "smoke", "--executor", "slurm"], "slurm"),
        (["run", "table1", "--workers", "0"], "0"),
        (["train", "--env", "rgsc/Nope-v0", "--steps", "10", "--out", "x"], "rgsc/Nope-v0"),
        (["train", "--env", "rgsc/Pendulum-v0", "--physics", "mass=-1", "--steps", "10",
          "--out", "x"], "-1"),
        (["train", "--env", "rgsc/Pendulum-v0", "--physics", "mass=abc", "--steps", "10",
          "--out", "x"], "abc"),
        (["train", "--env", "rgsc/Pendulum-v0", "--physics", "masss=2", "--steps", "10",
          "--out", "x"], "masss"),
        (["train", "--env", "rgsc/Pendulum-v0", "--steps", "0", "--out", "x"], "0"),
        (["status", "--profile", "nope"], "nope"),
        (["export", "--profile", "nope", "--out", "x"], "nope"),
        (["report", "--profile", "nope"], "nope"),
        (["report"], "--profile"),
        (["verify", "--runs-dir", "nope"], "nope"),
        (["verify", "--profile", "nope"], "nope"),
        (["frobnicate"], "frobnicate"),
    ],
)  # fmt: skip
def test_cli_bad_input_is_one_line_exit_2_and_store_untouched(
    argv, needle, tmp_path, monkeypatch, capsys
):
    monkeypatch.setenv("RGSC_RUNS", str(tmp_path / "store"))
    monkeypatch.chdir(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        code = main(argv)
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("rgsc: error:") and needle in err
    assert not (tmp_path / "store").exists()
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize(("var", "value"), [("RGSC_EXECUTOR", "slurm")])
def test_cli_bad_environment_variable_is_a_usage_error(var, value, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("RGSC_RUNS", str(tmp_path / "store"))
    monkeypatch.setenv(var, value)
    assert main(["run", "table1", "--profile", "smoke"]) == 2
    assert value in capsys.readouterr().err
    assert not (tmp_path / "store").exists()


@pytest.mark.parametrize("command", ["train", "export"])
def test_cli_output_folder_that_is_a_file_is_bad_input(command, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("RGSC_RUNS", str(tmp_path / "store"))
    (tmp_path / "taken").write_text("a file")
    argv = {"train": ["train", "--env", "rgsc/Pendulum-v0", "--steps", "10"],
            "export": ["export", "--profile", "smoke"]}[command]  # fmt: skip
    assert main([*argv, "--out", str(tmp_path / "taken")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--out" in err and "is a file" in err
    assert (tmp_path / "taken").read_text() == "a file"


@pytest.mark.parametrize(
    ("module", "name", "argv"),
    [
        ("rgsc.experiments.executors", "run_sweep", ["run", "table1", "--profile", "smoke"]),
        ("rgsc.training", "train_single",
         ["train", "--env", "rgsc/Pendulum-v0", "--steps", "10", "--out", "x"]),
    ],
)  # fmt: skip
def test_cli_error_during_the_work_is_exit_1_in_one_line(
    module, name, argv, tmp_path, monkeypatch, capsys
):
    """Only input validation gives exit 2; an error from the work is exit 1, with its type and
    message in one line."""
    import importlib

    def broken(*args, **kwargs):
        raise ValueError("deep inside the work\nsecond line")

    monkeypatch.setenv("RGSC_RUNS", str(tmp_path / "store"))
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(importlib.import_module(module), name, broken)
    assert main(argv) == 1
    assert capsys.readouterr().err == "rgsc: error: ValueError: deep inside the work\n"


@pytest.mark.parametrize("profile", ["quick", "paper"])
def test_committed_records_keep_their_hashes(profile):
    """Every committed record's folder is named by the hash the code gives its spec today.

    A renamed or re-defaulted config field, or any change to canonical JSON, would orphan
    these records: ``quick``'s 74 are exactly ``all_specs("quick")``, and each ``paper``
    record is a run of ``all_specs("paper")``, of the budget study or of the learner check.
    """
    from rgsc.experiments.plan import learner_check_specs
    from rgsc.paths import committed_runs

    root = committed_runs(profile)
    dirs = {p.name for p in root.iterdir() if (p / "spec.json").is_file()}
    assert dirs
    for name in dirs:
        stored = json.loads((root / name / "spec.json").read_text())
        spec = RunSpec.from_json_dict(stored)
        assert spec.hash == name
        assert spec.to_json_dict() == stored
    studies = budget_specs(profile) + learner_check_specs(profile)
    known = {s.hash for s in all_specs(profile)} | {s.hash for s in studies}
    if profile == "quick":
        assert dirs == {s.hash for s in all_specs("quick")}
    assert dirs <= known


def test_large_record_files_are_stored_compressed_and_read_back(tmp_path, monkeypatch):
    """Text over COMPRESS_OVER bytes goes to ``<name>.gz`` (same bytes every time, covered
    by DONE's checksums); the readers give the same text and frames for either form."""
    import rgsc.experiments.store as store_mod

    monkeypatch.setattr(store_mod, "COMPRESS_OVER", 100)
    store, spec = RunStore(tmp_path), _spec()
    store.begin(spec)
    small = "a,b\n1,2\n"
    large = "episode,return\n" + "".join(f"{i},{i / 7!r}\n" for i in range(50))
    assert store.write_text(spec, "eval.csv", small).name == "eval.csv"
    first = store.write_text(spec, "curve.csv", large)
    assert first.name == "curve.csv.gz" and not (first.parent / "curve.csv").exists()
    packed = first.read_bytes()
    store.write_text(spec, "curve.csv", large)
    assert first.read_bytes() == packed  # no time stamp in the header: same text, same bytes
    history = {"history": [{"step": i, "probabilities": [0.5, 0.5]} for i in range(20)]}
    store.write_json(spec, "curriculum.json", history)
    atomic_write_text(store.run_dir(spec) / "timings.json", '{"total_s": 1.0}')
    store.finish(spec)
    assert store.is_done(spec)
    assert "curve.csv.gz" in json.loads((store.run_dir(spec) / "DONE").read_text())["files"]
    assert store.read_text(spec, "curve.csv") == large
    assert store.load_curve(spec)["return"].tolist() == [i / 7 for i in range(50)]
    assert store.load_json(spec, "curriculum.json") == history
    assert store.load_eval(spec).to_dict("list") == {"a": [1], "b": [2]}
    assert store.has(spec, "curve.csv") and not store.has(spec, "checkpoints.csv")
    with pytest.raises(FileNotFoundError, match="checkpoints.csv"):
        store.read_text(spec, "checkpoints.csv")
    first.write_bytes(packed[:-4])  # a truncated archive is a corrupted run, redone
    with pytest.warns(UserWarning, match="curve.csv.gz does not match"):
        assert not store.is_done(spec)


def test_a_specs_hash_is_computed_once_and_a_changed_copy_has_its_own(monkeypatch):
    from rgsc.experiments import experiment_specs
    from rgsc.experiments.spec import RunSpec

    s = experiment_specs("table1", "smoke")[0]
    first = s.hash
    monkeypatch.setattr(RunSpec, "canonical_json", lambda self: "changed")
    assert s.hash == first  # the cached value: canonical_json is not called again
    monkeypatch.undo()
    other = dataclasses.replace(s, seed=s.seed + 1)
    assert other.hash != first and other.hash == RunSpec.from_json_dict(other.to_json_dict()).hash


def test_experiment_specs_are_made_once_per_profile_object_and_handed_out_fresh():
    import dataclasses

    from rgsc.experiments.plan import experiment_specs
    from rgsc.experiments.profiles import PROFILES

    first = experiment_specs("table1", "smoke")
    first.clear()  # a caller's list is its own
    again = experiment_specs("table1", "smoke")
    assert again and again == experiment_specs("table1", PROFILES["smoke"])
    smoke = PROFILES["smoke"]
    more = dataclasses.replace(smoke, trials={**smoke.trials, "table1": 2 * smoke.trials["table1"]})
    assert len(experiment_specs("table1", more)) == 2 * len(again)  # another profile, its own
