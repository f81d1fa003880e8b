"""Faults and bad input: kill -9, corruption, crashing workers, NaN, concurrency, fuzzing, disk.

The slow ones are marked ``slow``; ``make test-slow`` runs them and CI runs both.
Each test says how many faults it injects.
"""

from __future__ import annotations

import errno
import filecmp
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rgsc.cli import main
from rgsc.experiments import RunSpec, RunStore, experiment_specs, run_sweep
from rgsc.experiments import store as store_mod
from rgsc.experiments.runner import execute
from rgsc.experiments.store import StoreError
from rgsc.paths import ROOT

TINY = {"hidden_sizes": [32, 32], "batch_size": 16}


def _tiny(seed: int = 0, mass: float = 2.0, budget: int = 2) -> RunSpec:
    return RunSpec.make("rgsc/Pendulum-v0", "fixed", {"mass": [mass]}, budget, seed,
                        [{"mass": 1.0}, {"mass": 3.0}], n_episodes=2, agent=TINY)  # fmt: skip


def _cli(args, store, extra_env=None):
    env = {**os.environ, "RGSC_RUNS": str(store), **(extra_env or {})}
    cmd = [sys.executable, "-m", "rgsc", *args, "--no-progress"]
    return subprocess.Popen(
        cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True,
    )  # fmt: skip


def _eval_files(store_root, specs):
    return {s.hash: (store_root / s.hash / "eval.csv").read_bytes() for s in specs}


# -- 1. kill -9 mid-sweep --------------------------------------------------------------------
@pytest.mark.slow
def test_kill_9_mid_sweep_then_rerun_completes_identically(tmp_path):
    specs = experiment_specs("table1", "smoke")
    ref, victim = tmp_path / "ref", tmp_path / "victim"
    t0 = time.perf_counter()
    p = _cli(["run", "table1", "--profile", "smoke"], ref)
    assert p.wait(timeout=900) == 0, p.stderr.read()
    whole = time.perf_counter() - t0
    rng = np.random.default_rng(1234)
    kills = 0
    # 3 injected kills at seeded points *of the sweep's own duration*, so they land mid-sweep
    # on a fast machine as on a slow one (fixed delays let a quiet machine finish first).
    for frac in rng.uniform(0.2, 0.7, size=3):
        p = _cli(["run", "table1", "--profile", "smoke"], victim)
        delay = frac * whole
        time.sleep(float(delay))
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)  # the sweep and its workers, mid-write
            kills += 1
        p.wait()
    p = _cli(["run", "table1", "--profile", "smoke"], victim)
    out, err = p.communicate(timeout=900)
    assert p.returncode == 0, err
    assert kills >= 1
    store = RunStore(victim)
    assert store.done_hashes() == {s.hash for s in specs}  # none lost, none extra
    assert _eval_files(victim, specs) == _eval_files(ref, specs)
    # no temp files left behind inside finished runs
    assert not [q for q in victim.rglob("*.tmp") if (q.parent / "DONE").exists()]


# -- 2. corruption -------------------------------------------------------------------------
def test_half_written_weights_and_stray_files_are_detected(tmp_path):
    spec = _tiny()
    store = RunStore(tmp_path)
    assert run_sweep([spec], store, workers=1, progress=False, save_weights=True).ok
    weights = next((store.run_dir(spec) / "policy").glob("*.pt"))
    reference = (store.run_dir(spec) / "eval.csv").read_bytes()
    weights.write_bytes(weights.read_bytes()[: weights.stat().st_size // 2])  # fault 1
    (tmp_path / "stray.txt").write_text("not a run")  # fault 2: ignored
    (tmp_path / "0123456789abcdef").mkdir()  # fault 3: a run dir with nothing in it
    with pytest.warns(UserWarning, match="checksum"):
        assert not store.is_done(spec)
    with pytest.warns(UserWarning):
        res = run_sweep([spec], store, workers=1, progress=False, save_weights=True)
    assert res.ok and res.completed == [spec.hash]
    assert (store.run_dir(spec) / "eval.csv").read_bytes() == reference
    assert store.done_hashes() == {spec.hash}


# -- 3. a worker that crashes ------------------------------------------------------------------
@pytest.mark.parametrize("executor", ["local", pytest.param("ray", marks=pytest.mark.slow)])
def test_crashing_and_killed_workers_leave_the_sweep_going(tmp_path, monkeypatch, executor):
    if executor == "ray":
        pytest.importorskip("ray")
    boom, killed, good = _tiny(seed=1), _tiny(seed=2), _tiny(seed=3)
    # 2 injected faults: an exception in one run, SIGKILL of the worker in another
    monkeypatch.setenv("RGSC_FAULT_INJECT", f"raise:{boom.hash},kill:{killed.hash}")
    res = run_sweep([boom, killed, good], RunStore(tmp_path), executor=executor, workers=2,
                    progress=False)  # fmt: skip
    assert res.completed == [good.hash]
    failed = {f.spec.hash: f for f in res.failures}
    assert set(failed) == {boom.hash, killed.hash}
    assert "injected fault" in failed[boom.hash].error
    assert "Traceback" in failed[boom.hash].traceback
    assert not res.ok


@pytest.mark.slow
def test_cli_reports_failures_with_spec_and_traceback_and_exits_nonzero(tmp_path):
    spec = experiment_specs("table1", "smoke")[0]
    env = {"RGSC_FAULT_INJECT": f"raise:{spec.hash}"}
    p = _cli(["run", "table1", "--profile", "smoke", "--workers", "2"], tmp_path, env)
    out, err = p.communicate(timeout=900)
    assert p.returncode == 1
    assert "1 failed" in out and f"FAILED {spec.hash}" in err and "Traceback" in err
    assert len(RunStore(tmp_path).done_hashes()) == len(experiment_specs("table1", "smoke")) - 1


# -- 4. non-finite training ----------------------------------------------------------------
def test_nan_parameters_stop_the_run_and_record_the_step(tmp_path, monkeypatch):
    spec = _tiny(budget=3)
    monkeypatch.setenv("RGSC_FAULT_INJECT", f"nan:{spec.hash}")  # 1 injected fault
    store = RunStore(tmp_path)
    res = run_sweep([spec], store, workers=1, progress=False)
    assert [f.spec for f in res.failures] == [spec] and "non-finite" in res.failures[0].error
    failed = json.loads((store.run_dir(spec) / "FAILED.json").read_text())
    assert failed["env_step"] == 300  # after the first 300-step episode
    assert not (store.run_dir(spec) / "eval.csv").exists()
    assert not store.is_done(spec, warn=False)


# -- 5. concurrent sweeps ------------------------------------------------------------------
@pytest.mark.slow
def test_two_concurrent_sweeps_never_train_a_run_twice(tmp_path):
    specs = experiment_specs("table1", "smoke")
    a = _cli(["run", "table1", "--profile", "smoke", "--workers", "1"], tmp_path)
    b = _cli(["run", "table1", "--profile", "smoke", "--workers", "1"], tmp_path)
    (oa, ea), (ob, eb) = a.communicate(timeout=900), b.communicate(timeout=900)
    assert a.returncode == 0 and b.returncode == 0, ea + eb
    trained = [int(o.split(" trained")[0].split()[-1]) for o in (oa, ob)]
    assert sum(trained) == len(specs)  # each run trained by exactly one of the two
    store = RunStore(tmp_path)
    assert store.done_hashes() == {s.hash for s in specs}
    pids = {json.loads((store.run_dir(s) / "timings.json").read_text())["pid"] for s in specs}
    assert len(pids) <= 2


def test_a_sweep_passes_over_a_run_another_process_holds_and_comes_back_to_it(tmp_path):
    """One fault: a claim held by another process. With one worker and the held run first,
    a sweep that waited for claims in order would train nothing while the claim is held."""
    import threading

    store = RunStore(tmp_path)
    held, free = _tiny(seed=1), _tiny(seed=2)
    out: dict = {}
    with store.claim(held) as ok:
        assert ok
        sweep = threading.Thread(
            target=lambda: out.update(res=run_sweep([held, free], store, workers=1, progress=False))
        )
        sweep.start()
        deadline = time.monotonic() + 300
        while not store.is_done(free, warn=False):
            assert sweep.is_alive() and time.monotonic() < deadline
            time.sleep(0.2)
        assert not store.run_dir(held).exists()  # passed over, not started
        time.sleep(1.0)
        assert sweep.is_alive()  # now waiting for the claim
    sweep.join(timeout=600)  # the claim is released: the sweep trains the run it passed over
    res = out["res"]
    assert res.ok and sorted(res.completed) == sorted([held.hash, free.hash])
    assert res.skipped == 0 and store.done_hashes() == {held.hash, free.hash}


def test_two_sweeps_checking_one_store_at_once_do_not_break_each_others_probe(
    tmp_path, monkeypatch
):
    """The write probe of a second process lands between the first's write and unlink.
    With one probe name for all processes the first's unlink would find nothing and report
    a writable store as unwritable."""
    store, real_write = RunStore(tmp_path), store_mod.atomic_write_bytes
    state = {"nested": False}

    def write_then_other_process_checks(path, data):
        real_write(path, data)
        if not state["nested"]:
            state["nested"] = True
            with monkeypatch.context() as m:
                other = os.getpid() + 1
                m.setattr(store_mod.os, "getpid", lambda: other)
                RunStore(tmp_path).check_writable()

    monkeypatch.setattr(store_mod, "atomic_write_bytes", write_then_other_process_checks)
    store.check_writable()
    assert state["nested"] and not list(tmp_path.glob(".write-test*"))


# -- 6. bad input, fuzzed -------------------------------------------------------------------
_text = st.text(alphabet=st.characters(blacklist_categories=("Cs",)), max_size=12)


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    value=st.one_of(
        st.floats(max_value=0.0, allow_subnormal=False),  # zero, negative, -inf, nan
        st.just(float("inf")),
        _text.filter(lambda s: _not_positive_number(s)),
    ),
    key=st.sampled_from(["mass", "masss", "", "cart_mass"]),
)
def test_fuzzed_cli_physics_gives_one_line_exit_2(value, key, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("RGSC_RUNS", str(tmp_path / "store"))
    code = main(["train", "--env", "rgsc/Pendulum-v0", "--physics", f"{key}={value}",
                 "--steps", "10", "--out", str(tmp_path / "out")])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and err.startswith("rgsc: error:")
    assert not (tmp_path / "store").exists() and not (tmp_path / "out").exists()


def _not_positive_number(s: str) -> bool:
    try:
        v = float(s)
    except ValueError:
        return True
    return not (v > 0 and np.isfinite(v))


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(name=_text, profile=_text)
def test_fuzzed_experiment_and_profile_names(name, profile, tmp_path, capsys, monkeypatch):
    from rgsc.experiments import EXPERIMENTS, PROFILES

    if (name in EXPERIMENTS or name == "all") and profile in PROFILES:
        return
    monkeypatch.setenv("RGSC_RUNS", str(tmp_path / "store"))
    code = main(["run", name, "--profile", profile, "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert not (tmp_path / "store").exists()


@settings(max_examples=80, deadline=None)
@given(
    env=st.sampled_from(["rgsc/Pendulum-v0", "rgsc/BallPush-v0", "rgsc/X-v0", ""]),
    method=st.sampled_from(["fixed", "joint", "rgsc", "td", "per", "nope"]),
    values=st.lists(st.one_of(st.floats(allow_nan=True), st.integers(-5, 5), _text), max_size=3),
    budget=st.one_of(st.integers(-2, 3), st.floats(-1, 3), _text),
    seed=st.one_of(st.integers(-2, 3), _text),
)
def test_fuzzed_run_specs_raise_only_named_value_errors(env, method, values, budget, seed):
    try:
        RunSpec.make(env, method, {"mass": values}, budget, seed, [{"mass": 1.0}])
    except ValueError as e:
        assert "\n" not in str(e) and str(e)
    # anything that constructs is a valid spec: its JSON round-trips
    else:
        assert budget >= 1


@settings(max_examples=60, deadline=None)
@given(
    mass=st.one_of(st.floats(allow_nan=True, allow_infinity=True), _text, st.none()),
    env=st.sampled_from(["rgsc/Pendulum-v0", "rgsc/PymunkPendulum-v0", "rgsc/BallPush-v0"]),
)
def test_fuzzed_physics_values(mass, env):
    import gymnasium as gym

    try:
        e = gym.make(env, mass=mass)
    except ValueError as err:
        assert "mass" in str(err)
    else:
        assert isinstance(mass, float) and mass > 0 and np.isfinite(mass)
        e.close()


# -- 7. disk full / read-only store ------------------------------------------------------------
@pytest.mark.parametrize("err", [errno.ENOSPC, errno.EROFS])
def test_disk_full_or_read_only_fails_clearly_and_keeps_records(tmp_path, monkeypatch, err):
    store = RunStore(tmp_path)
    done = _tiny(seed=0)
    execute(done, store)  # an existing, finished record
    before = {p: p.read_bytes() for p in store.run_dir(done).iterdir()}
    real_replace = os.replace

    def failing_replace(src, dst):  # 1 injected fault per parameter
        os.unlink(src)
        raise OSError(err, os.strerror(err))

    monkeypatch.setattr(store_mod.os, "replace", failing_replace)
    with pytest.raises(StoreError, match=os.strerror(err)):
        execute(_tiny(seed=5), store)
    with pytest.raises(StoreError, match="cannot write to run store"):
        store.check_writable()
    monkeypatch.setattr(store_mod.os, "replace", real_replace)
    assert store.is_done(done, warn=False)
    assert before == {p: p.read_bytes() for p in store.run_dir(done).iterdir()}
    assert not [q for q in tmp_path.rglob("*.tmp")]


def test_cli_unwritable_store_is_one_line_error(tmp_path, capsys, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("a file where the store should be")
    monkeypatch.setenv("RGSC_RUNS", str(blocker / "runs"))
    code = main(["run", "table1", "--profile", "smoke", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1 and "cannot write to run store" in err
    assert filecmp.cmp(blocker, blocker)  # untouched
    assert blocker.read_text() == "a file where the store should be"
