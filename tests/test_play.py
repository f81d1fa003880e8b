"""``rgsc play`` and ``rgsc runs``: a saved policy's episode as a GIF, its frames and its
trajectory, the protocol's numbers from the same episode, and bad input refused before any work.

Every test reads a committed ``paper`` run (read-only) and writes under ``tmp_path`` only."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest
from PIL import Image

from rgsc import play
from rgsc.cli import main
from rgsc.evaluation import eval_seeds, pendulum_angle
from rgsc.paths import committed_runs
from rgsc.rollout import rollout

#: Table 1, trained on mass 10, seed 0, in the committed paper records.
RUN = "2ced29e4afb88109"
RUN_DIR = committed_runs("paper") / RUN

pytestmark = pytest.mark.skipif(
    not (RUN_DIR / "policy" / "policy.json").is_file(), reason="committed paper run absent"
)


def _gif(path):
    im = Image.open(path)
    return im.n_frames, im.size


def test_a_20_step_gif_has_a_frame_per_state(tmp_path, capsys):
    out = tmp_path / "swing.gif"
    assert main(["play", RUN, "--physics", "mass=10", "--steps", "20", "--out", str(out)]) == 0
    assert _gif(out) == (21, (320, 320))  # the start and one frame per step
    text = capsys.readouterr().out
    assert "20 steps" in text and "21 frames" in text and str(out) in text
    every = tmp_path / "every.gif"
    assert main(["play", RUN, "--steps", "20", "--every", "5", "--out", str(every)]) == 0
    assert _gif(every)[0] == 5  # states 0, 5, 10, 15, 20
    assert sorted(p.name for p in tmp_path.iterdir()) == ["every.gif", "swing.gif"]


def test_the_same_choices_give_the_same_bytes(tmp_path):
    a, b = tmp_path / "a.gif", tmp_path / "b.gif"
    for out in (a, b):
        argv = ["play", str(RUN_DIR), "--physics", "mass=4", "--steps", "15", "--out", str(out)]
        assert main(argv) == 0
    assert a.read_bytes() == b.read_bytes()


def test_the_table_form_finds_the_same_run(tmp_path):
    job = play.prepare(
        None, out=tmp_path / "x.gif", table="table1", profile="paper", train={"mass": 10.0}
    )
    assert job.run.name == RUN and job.physics == {"mass": 10.0}  # default: trained on
    job3 = play.prepare(
        None, out=tmp_path / "x.gif", table="table3", method="fixed", train={"mass": 10.0}
    )
    assert job3.run.name == RUN
    rgsc = play.prepare(None, out=tmp_path / "x.gif", table="table3", method="rgsc", seed=1)
    assert json.loads((rgsc.run / "spec.json").read_text())["method"] == "rgsc"
    assert list(tmp_path.iterdir()) == []  # prepare writes nothing


def test_the_recorded_episode_is_the_protocols(tmp_path):
    """The single env with frames follows the batched rollout the protocol scores, past the
    registered 300 steps (the time limit lifted)."""
    policy, _ = play.load_run(RUN_DIR)
    rec = play.record(policy, "rgsc/Pendulum-v0", {"mass": 10.0}, 400, render=False)
    assert rec.n_steps == 400 and rec.frames == [] and not rec.terminated
    ro = rollout(policy, "rgsc/Pendulum-v0", [{"mass": 10.0}], eval_seeds(1), time_limit=400)
    dev = np.degrees(np.abs(pendulum_angle(ro.obs[0], "gym")))
    np.testing.assert_array_equal(rec.deviation_deg, dev)
    assert play.window_max(rec.deviation_deg, 300) == pytest.approx(dev[201:301].max())


def _no_policy_run(tmp_path):
    run = tmp_path / "store" / "0123456789abcdef"
    run.mkdir(parents=True)
    (run / "spec.json").write_text((RUN_DIR / "spec.json").read_text())
    (run / "DONE").write_text("")
    return run


BAD = [
    (["ffffffffffffffff"], "'ffffffffffffffff'"),
    ([RUN, "--physics", "length=2"], "'length'"),
    ([RUN, "--physics", "mass=-1"], "mass=-1"),
    ([RUN, "--steps", "0"], "'0'"),
    ([RUN, "--steps", "-5"], "'-5'"),
    ([RUN, "--every", "0"], "'0'"),
    (["--table", "table9", "--train", "mass=10"], "'table9'"),
    (["--table", "table1", "--train", "mass=3"], "'mass=3'"),
    (["--table", "table1", "--train", "mass=10", "--seed", "99"], "99"),
    (["--table", "table3", "--method", "bogus"], "'bogus'"),
    ([RUN, "--seed", "1"], "--seed"),
    ([], "say which run"),
]


@pytest.mark.parametrize(
    "argv,needle", BAD, ids=lambda x: " ".join(x) if isinstance(x, list) else None
)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(argv, needle, tmp_path, capsys):
    out = tmp_path / "out" / "x.gif"
    assert main(["play", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("rgsc: error:") and err.count("\n") == 1 and needle in err, err
    assert list(tmp_path.iterdir()) == []


def test_a_run_without_a_saved_policy_is_bad_input(tmp_path, capsys):
    run = _no_policy_run(tmp_path)
    out = tmp_path / "x.gif"
    assert main(["play", str(run), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "no saved policy" in err and run.name in err and not out.exists()


@pytest.mark.parametrize("name", ["x.avi", "x"])
def test_an_unknown_format_is_bad_input(name, tmp_path, capsys):
    assert main(["play", RUN, "--out", str(tmp_path / name)]) == 2
    assert name in capsys.readouterr().err and list(tmp_path.iterdir()) == []


def test_mp4_without_ffmpeg_is_bad_input(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("shutil.which", lambda name: None)
    assert main(["play", RUN, "--out", str(tmp_path / "x.mp4")]) == 2
    err = capsys.readouterr().err
    assert "ffmpeg" in err and "x.mp4" in err and list(tmp_path.iterdir()) == []


def test_a_hash_is_looked_up_in_rgsc_runs(tmp_path, monkeypatch, capsys):
    run = _no_policy_run(tmp_path)
    monkeypatch.setenv("RGSC_RUNS", str(run.parent))
    assert play.resolve_run("0123456789ab") == run.resolve()  # a unique prefix
    assert main(["play", RUN, "--out", str(tmp_path / "x.gif")]) == 2  # not in $RGSC_RUNS
    assert RUN in capsys.readouterr().err


def test_rgsc_runs_lists_the_committed_runs(capsys):
    assert main(["runs", "--profile", "paper", "--table", "table1"]) == 0
    text = capsys.readouterr().out
    row = next(line for line in text.splitlines() if line.startswith(RUN))
    assert row.split() == [RUN, "table1", "Pendulum-v0", "fixed", "mass=10", "0", "True", "True"]
    assert "40 of 40 runs have a saved policy" in text
    assert main(["runs", "--table", "nope"]) == 2
    assert "'nope'" in capsys.readouterr().err


def test_gif_bytes_reads_back():
    frames = [np.full((8, 10, 3), i * 40, dtype=np.uint8) for i in range(4)]
    im = Image.open(io.BytesIO(play.gif_bytes(frames, fps=20)))
    assert im.n_frames == 4 and im.size == (10, 8) and im.info["duration"] == 50


def test_the_explorer_does_not_depend_on_the_callers_torch_threads(tmp_path):
    """The explorer evaluates on one torch thread, as the re-scoring does: the same choice
    gives the same trajectory whatever thread count the process runs with."""
    import torch

    from rgsc.reporting import ReportContext, explore

    ctx = ReportContext.create("paper", results_dir=str(tmp_path), figures_dir=str(tmp_path))
    before = torch.get_num_threads()
    seen = []
    try:
        for n in (1, 2):
            torch.set_num_threads(n)
            ex = explore.explore(ctx, "table1", "mass=10", steps=20)
            assert torch.get_num_threads() == n  # restored
            seen.append(ex)
    finally:
        torch.set_num_threads(before)
    assert seen[0].run == RUN_DIR.resolve()
    assert seen[0].values.shape == (6, max(seen[0].Ts) + 1)
    assert np.array_equal(seen[0].values, seen[1].values, equal_nan=True)
