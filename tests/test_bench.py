"""The benchmark script runs at ``--size tiny`` and writes its JSON and markdown.

CI installs only ``.[dev,ray]``: the SB3 parts must then be skipped cleanly, which the first
test forces with ``--no-sb3`` whether or not SB3 is installed. The second runs the SB3
sections (training throughput and time to success) when SB3 is installed.
"""

from __future__ import annotations

import importlib.util
import itertools
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
HAS_SB3 = importlib.util.find_spec("stable_baselines3") is not None


def _run(tmp_path: Path, *extra: str) -> dict:
    cmd = [sys.executable, "-m", "benchmarks.bench", "--size", "tiny", "--repeats", "1"]
    cmd += ["--out", str(tmp_path)]
    proc = subprocess.run([*cmd, *extra], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    jf, mf = tmp_path / "bench_tiny.json", tmp_path / "bench_tiny.md"
    assert jf.is_file() and mf.is_file()
    res = json.loads(jf.read_text())  # strict JSON: no NaN/Infinity
    md = mf.read_text()
    assert "| measure | rgsc | SB3 | ratio rgsc/SB3 | target | result |" in md
    for key in ("cpu_model", "cores", "torch", "date", "stable_baselines3"):
        assert key in res["meta"]
    assert res["meta"]["cores"] >= 1
    for key in ("load_start", "load_end", "size", "repeats", "targets", "table", "wall_s"):
        assert key in res
    return res


@pytest.mark.slow
@pytest.mark.timeout(240)
def test_bench_tiny_without_sb3(tmp_path):
    res = _run(tmp_path, "--no-sb3")
    s = res["sections"]
    assert set(s) == {"train", "sweep", "success", "eval", "curriculum", "quick"}
    # SB3's parts are marked skipped, rgsc's measured.
    assert s["train"]["rgsc"]["median"] > 0
    assert "skipped" in s["train"]["sb3"] and s["train"]["ratio_rgsc_sb3"] is None
    assert "skipped" in s["success"]["sb3"] and "env_steps" in s["success"]["rgsc"]
    assert s["sweep"]["gross_updates_per_s"]["median"] > 0
    assert (
        s["sweep"]["pool_startup_s"]["median"] is None or s["sweep"]["pool_startup_s"]["median"] > 0
    )
    assert s["eval"]["speedup"]["median"] > 1.0
    # The batched protocol and the plain loop measure the same thing.
    assert s["eval"]["max_abs_diff_deg"] < 1e-2
    assert "overhead" in s["curriculum"] and "in_run_share" in s["curriculum"]
    assert s["quick"]["kind"] in ("estimate", "measured")
    # One pass/fail per target; the SB3 one is undecided without SB3.
    assert res["targets"]["train"] is None
    assert set(res["targets"]) == {"train", "sweep", "eval", "curriculum"}
    assert all(isinstance(res["targets"][k], bool) for k in ("sweep", "eval", "curriculum"))


@pytest.mark.slow
@pytest.mark.timeout(240)
@pytest.mark.skipif(not HAS_SB3, reason="stable-baselines3 not installed (the bench extra)")
def test_bench_tiny_with_sb3(tmp_path):
    res = _run(tmp_path, "--sections", "train,success")
    s = res["sections"]
    assert s["train"]["sb3"]["median"] > 0 and s["train"]["ratio_rgsc_sb3"] > 0
    assert s["train"]["sb3_flush_denormal"]["median"] > 0
    assert isinstance(res["targets"]["train"], bool)
    assert "env_steps" in s["success"]["sb3"]
    assert res["meta"]["stable_baselines3"]


def test_quick_wallclock_compares_records_byte_for_byte(tmp_path):
    """benchmarks/quick_wallclock.py's verdict per record (its full run takes an hour)."""
    from benchmarks.quick_wallclock import COMPARED, compare

    ref, new = tmp_path / "ref", tmp_path / "new"
    for d in (ref, new):
        d.mkdir()
        for name in COMPARED[:2]:
            (d / name).write_text("a,b\n1,2\n")
        (d / "timings.json").write_text(json.dumps({"total_s": len(d.name)}))
    assert compare(new, ref) == "no reference"  # not finished: no DONE marker
    (ref / "DONE").write_text("")
    assert compare(new, ref) == "same"  # timings.json differs and is not compared
    (ref / "curve.csv").write_text("a,wall_time,b\n1,0.5,2\n")
    (new / "curve.csv").write_text("a,wall_time,b\n1,0.7,2\n")
    assert compare(new, ref) == "same"  # so does the curve's wall-clock column
    (new / "curve.csv").write_text("a,wall_time,b\n1,0.5,3\n")
    (new / "curriculum.json").write_text("{}")
    assert compare(new, ref) == "differs: curve.csv, curriculum.json"


def test_quick_wallclock_names_the_machines_that_made_the_reference(tmp_path):
    """Bits are the same on the same CPU only, so the verdict says which CPUs made the reference."""
    from benchmarks.quick_wallclock import reference_machines

    for h, timings in [("a", {"machine": "vm (CPU X, 2 cores)"}), ("b", {"total_s": 1.0})]:
        (tmp_path / h).mkdir()
        (tmp_path / h / "timings.json").write_text(json.dumps(timings))
    assert reference_machines(tmp_path, ["a", "b", "missing"]) == ["unknown", "vm (CPU X, 2 cores)"]


def _short_record(tmp_path: Path, method: str):
    """A finished record (a cart-pole run of 400 env steps) in a store of its own."""
    from rgsc.experiments import RunSpec, RunStore
    from rgsc.experiments.runner import execute

    tests = [{"cart_mass": 1.0, "pole_mass": 0.1}]
    variables = {"cart_mass": [1.0], "pole_mass": [0.1]}
    if method != "fixed":
        variables = {"cart_mass": [1.0, 3.0], "pole_mass": [0.1]}
    spec = RunSpec.make("rgsc/CartPoleContinuous-v0", method, variables, 0, 1, tests,
                        budget_steps=400, n_episodes=1)  # fmt: skip
    store = RunStore(tmp_path / "ref")
    execute(spec, store)
    return spec, store


@pytest.mark.parametrize("method", ["fixed", "rgsc"])
def test_replay_records_checks_the_start_of_each_record(tmp_path, method, capsys, monkeypatch):
    """A shorter run of a record's spec is the record's start, bit for bit; a run that is
    not (here: another seed) fails the check, and a store with no record made on this CPU
    compares nothing and says so."""
    import dataclasses

    import pandas as pd

    from benchmarks import replay_records as rr

    spec, store = _short_record(tmp_path, method)
    out_json = tmp_path / "replay.json"
    args = ["--reference", str(store.root), "--steps", "150", "--out", str(out_json)]
    monkeypatch.delenv("NPY_DISABLE_CPU_FEATURES", raising=False)
    assert rr.main(args) == 0
    out = capsys.readouterr().out
    assert f"same     {spec.hash}" in out and "1 of 1 records replayed the same" in out
    result = json.loads(out_json.read_text())
    assert (result["same"], result["replayed"], result["records"][0]["hash"]) == (1, 1, spec.hash)
    assert result["numpy_disabled_cpu_features"] is None

    ref, new = store.run_dir(spec), tmp_path / "new"
    new.mkdir()
    curve = pd.read_csv(ref / "curve.csv")
    curve.head(2).to_csv(new / "curve.csv", index=False)
    (new / "curriculum.json").write_text((ref / "curriculum.json").read_text())
    assert rr.compare_prefix(new, ref) == "same"
    curve.loc[1, "return"] += 1.0
    curve.head(2).to_csv(new / "curve.csv", index=False)
    assert rr.compare_prefix(new, ref) == "differs: curve.csv (from row 2)"
    if method == "rgsc":  # a bandit step that differs is named by its row, counted from 1
        cur = json.loads((ref / "curriculum.json").read_text())
        cur["history"][1]["raw_payoff"] += 1e-12
        (new / "curriculum.json").write_text(json.dumps(cur))
        assert rr.compare_prefix(new, ref) == (
            "differs: curve.csv (from row 2), curriculum.json history (from row 2)"
        )

    short = rr.shortened
    monkeypatch.setattr(rr, "shortened", lambda s, episodes, steps: dataclasses.replace(
        short(s, episodes, steps), seed=s.seed + 1))  # fmt: skip
    assert rr.main(args) == 1
    assert "differs: curve.csv" in capsys.readouterr().out

    made_on = json.loads((store.run_dir(spec) / "timings.json").read_text())["machine"]
    monkeypatch.setattr(rr, "machine_label", lambda: "another machine")
    assert rr.main(args) == 2
    assert "nothing compared" in capsys.readouterr().out
    # --machine names the records to replay where this machine's label is not theirs, and a
    # replay with NumPy kernels switched off (read by NumPy at import) names them
    monkeypatch.setenv("NPY_DISABLE_CPU_FEATURES", "X86_V4")
    assert rr.main([*args, "--machine", made_on]) == 1  # the seed is still another
    out = capsys.readouterr().out
    assert f"on another machine (records made on {made_on}) with NumPy's X86_V4 kernels off" in out
    result = json.loads(out_json.read_text())
    assert result["records_made_on"] == made_on and result["records"][0]["verdict"] != "same"
    assert result["numpy_disabled_cpu_features"] == "X86_V4"


def test_replay_records_keeps_bandit_steps_whole():
    """A replay in episodes is rounded up to whole bandit steps (a cut step would evaluate
    after fewer episodes than the record's) and never exceeds the record's budget."""
    from benchmarks.replay_records import shortened
    from rgsc.experiments import RunSpec

    tests = [{"mass": 2.0}]
    rgsc = RunSpec.make("rgsc/Pendulum-v0", "rgsc", {"mass": [2.0, 4.0]}, 300, 0, tests)
    assert shortened(rgsc, 10, 3000).budget_episodes == 12
    fixed = RunSpec.make("rgsc/Pendulum-v0", "fixed", {"mass": [2.0]}, 8, 0, tests)
    assert shortened(fixed, 10, 3000).budget_episodes == 8
    steps = RunSpec.make("rgsc/CartPoleContinuous-v0", "fixed",
                         {"cart_mass": [1.0], "pole_mass": [0.1]}, 0, 0,
                         [{"cart_mass": 1.0, "pole_mass": 0.1}], budget_steps=320_000)  # fmt: skip
    assert shortened(steps, 10, 3000).budget_steps == 3000


@pytest.mark.parametrize("grad", ["manual", "autograd"])
@pytest.mark.parametrize("hidden", [(400, 300), (32, 16, 8)])
def test_matmul_floor_counts_every_matmul_of_the_update(grad, hidden):
    """The bench's fp32 floor replays the matmuls one update dispatches: their FLOPs must be
    the update's, worked out by hand (a capture that missed ``linear`` once reported 62 of
    140 MFLOP)."""
    import numpy as np

    from benchmarks import bench
    from rgsc.agents import DDPG, DDPGConfig

    cfg = DDPGConfig(device="cpu", hidden_sizes=hidden, batch_size=16, grad=grad)
    agent = DDPG(3, 2, np.ones(2, np.float32), cfg, seed=0)
    rng = np.random.default_rng(0)
    for _ in range(40):
        o, o2 = rng.normal(size=(2, 3)).astype(np.float32)
        agent.buffer.add(o, rng.uniform(-1, 1, 2).astype(np.float32), -1.0, o2, False)
    agent._update()
    calls, flops = bench.capture_matmuls(agent._update)
    b, o, a, h = 16, 3, 2, list(hidden)
    actor_sizes = [o, *h, a]
    actor_fwd = sum(x * y for x, y in itertools.pairwise(actor_sizes))
    top = [*h[2:], 1]  # the critic above its joint layer: out sizes of h[1:]
    upper = sum(x * y for x, y in zip(h[1:], top, strict=True))
    critic_fwd = o * h[0] + h[0] * h[1] + a * h[1] + upper
    # Critic loss: every weight's gradient, every layer's input gradient but the inputs'
    # (observation and action: no parameter needs them).
    critic_back = 2 * critic_fwd - o * h[0] - a * h[1]
    # Actor loss: the critic's input gradients down to the action only; the actor's weights
    # and inputs but its first layer's input.
    critic_to_action = a * h[1] + upper
    actor_back = 2 * actor_fwd - o * h[0]
    per_update = (
        2 * b * (2 * actor_fwd + 3 * critic_fwd + critic_back + critic_to_action + actor_back)
    )
    assert flops == per_update
    assert len(calls) > 0


def test_render_rewrites_the_report_from_its_json_and_names_the_quick_files_machine(tmp_path):
    """``--render`` rebuilds the markdown from a results JSON without measuring; the quick
    profile's row names the CPU of `make bench-quick`'s file, which may be another machine's."""
    from benchmarks.bench.report import to_markdown
    from benchmarks.bench.run import main

    res = json.loads((ROOT / "benchmarks" / "results" / "bench_full.json").read_text())
    res["sections"]["quick"] = {"kind": "measured", "wall_s": 1800.0, "data": {"cpu": "CPU Y"}}
    (tmp_path / "bench_full.json").write_text(json.dumps(res))
    assert main(["--render", "--out", str(tmp_path)]) == 0
    md = (tmp_path / "bench_full.md").read_text()
    assert md == to_markdown(res)
    assert "| Quick profile wall clock (measured by `make bench-quick` on CPU Y) | 30 min |" in md
    with pytest.raises(SystemExit) as e:
        main(["--render", "--out", str(tmp_path / "empty")])
    assert e.value.code == 2
