"""``rgsc play``: every choice checked before any work (:func:`prepare`, a :class:`Job`), the
episode recorded and written (:func:`play`), and one line on what was played
(:func:`describe`)."""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rgsc.envs import ENVS
from rgsc.evaluation import eval_seeds
from rgsc.play.animation import check_out, write_animation
from rgsc.play.recording import (
    DEFAULT_WIDTH,
    Policy,
    Recording,
    check_physics,
    record,
    window_max,
)
from rgsc.play.runs import load_run, resolve_run, select_run


@dataclass
class Job:
    """A checked ``rgsc play``: everything is valid once it exists; :func:`play` does the work."""

    run: Path
    policy: Policy
    spec: dict[str, Any]
    env_id: str
    physics: dict[str, float]
    steps: int
    seed: int
    every: int
    width: int
    fps: float | None
    out: Path


def prepare(
    run: str | None = None,
    *,
    out: str | os.PathLike,
    table: str | None = None,
    profile: str = "paper",
    train: Mapping[str, float] | None = None,
    method: str | None = None,
    seed: int | None = None,
    physics: Mapping[str, float] | None = None,
    steps: int | None = None,
    episode: int = 0,
    every: int = 1,
    width: int = DEFAULT_WIDTH,
    fps: float | None = None,
) -> Job:
    """Check every choice of ``rgsc play`` before any work: ``ValueError`` naming the bad one.

    The run is ``run`` (a folder or a hash) or ``table``'s run with ``train``, ``method`` and
    ``seed`` (the training seed, default 0) in ``profile``. The test physics default to the
    run's training setting (a fixed run's), else the env's defaults; the episode starts from
    the protocol's test start ``episode`` (``reset(seed=EVAL_SEED + episode)``).
    """
    target = check_out(out)
    if run is not None and table is not None:
        raise ValueError(f"give a run ({run!r}) or --table ({table!r}), not both")
    if run is None and table is None:
        raise ValueError("say which run: a run folder or hash, or --table with --train/--seed")
    if run is not None:
        for name, value in (("--train", train), ("--method", method), ("--seed", seed)):
            if value:
                raise ValueError(f"{name} {value!r} picks a run with --table; the test start is "
                                 "--episode")  # fmt: skip
        folder = resolve_run(run)
    else:
        folder = select_run(table, profile=profile, train=train, method=method, seed=seed or 0)  # type: ignore[arg-type]
    for name, value in (("--steps", steps), ("--every", every), ("--fps", fps)):
        if value is not None and not value > 0:
            raise ValueError(f"{name} must be positive, got {value!r}")
    if not int(episode) >= 0:
        raise ValueError(f"--episode must be >= 0, got {episode!r}")
    if not int(width) >= 0:
        raise ValueError(f"--width must be >= 0, got {width!r}")
    policy, spec = load_run(folder)
    env_id = spec["env_id"]
    if physics:
        test = check_physics(env_id, physics)
    else:
        variables = spec.get("variables", {})
        single = {k: float(v[0]) for k, v in variables.items() if len(v) == 1}
        test = single if len(single) == len(variables) else {}
    steps = ENVS[env_id][1] if steps is None else int(steps)
    start = eval_seeds(int(episode) + 1)[int(episode)]
    return Job(folder, policy, spec, env_id, test, steps, start, int(every), int(width), fps,
               target)  # fmt: skip


def play(job: Job) -> tuple[Path, Recording]:
    """Record ``job``'s episode and write its animation; returns (path, recording)."""
    rec = record(job.policy, job.env_id, job.physics, job.steps, job.seed, every=job.every,
                 width=job.width)  # fmt: skip
    fps = job.fps if job.fps is not None else rec.fps
    return write_animation(rec.frames, job.out, fps), rec


def describe(job: Job, rec: Recording) -> str:
    """One line on what was played, for ``rgsc play``."""
    from rgsc.evaluation import THRESHOLD_DEG, WINDOW

    spec = job.spec
    trained = ",".join(
        f"{k}={'/'.join(f'{v:g}' for v in vs)}" for k, vs in spec.get("variables", {}).items()
    )
    test = ",".join(f"{k}={v:g}" for k, v in rec.physics.items()) or "defaults"
    line = (f"run {job.run.name} ({spec.get('method', '?')} on {trained}, seed "
            f"{spec.get('seed', '?')}) on {job.env_id} {test}: {rec.n_steps} steps from start "
            f"seed {rec.seed}")  # fmt: skip
    if rec.terminated:
        line += " (terminated)"
    dev = rec.deviation_deg
    if dev is not None and rec.n_steps >= WINDOW:
        m = window_max(dev, rec.n_steps)
        verdict = "below" if m < THRESHOLD_DEG else "not below"
        line += (f"; max deviation over the last {WINDOW} steps {m:.1f}° ({verdict} the "
                 f"protocol's {THRESHOLD_DEG:g}°)")  # fmt: skip
    return line
