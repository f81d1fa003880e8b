"""Finding the saved runs to play: by folder or hash (:func:`resolve_run`), by table, training
setting and seed (:func:`select_run`), and the list of what can be played (:func:`list_runs`,
``rgsc runs``)."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rgsc.agents.policy import has_policy
from rgsc.envs import ENVS
from rgsc.paths import ROOT, committed_runs
from rgsc.play.recording import check_physics

#: What :func:`list_runs` and :func:`select_run` know as tables besides the paper's experiments.
EXTRA_TABLES = ("budgets", "learner_check")


def run_stores() -> list[Path]:
    """Where hashes are looked up: ``$RGSC_RUNS`` if set, else the committed ``paper`` and
    ``quick`` records and the local store ``runs/``."""
    if os.environ.get("RGSC_RUNS"):
        return [Path(os.environ["RGSC_RUNS"]).expanduser()]
    return [committed_runs("paper"), committed_runs("quick"), ROOT / "runs"]


def resolve_run(text: str) -> Path:
    """A run folder (a path), or a run's hash or its unique prefix (6+ characters) in
    :func:`run_stores`. ``ValueError`` naming ``text`` when there is none or several."""
    p = Path(text).expanduser()
    if p.is_dir():
        return p
    name = str(text)
    if len(name) >= 6 and all(c in "0123456789abcdef" for c in name):
        hits = sorted(
            {d.resolve() for root in run_stores() if root.is_dir() for d in root.glob(name + "*")
             if d.is_dir() and (d / "spec.json").is_file()}
        )  # fmt: skip
        if len(hits) == 1:
            return hits[0]
        if len(hits) > 1:
            raise ValueError(f"run {name!r} is ambiguous: {len(hits)} runs start with it")
    where = ", ".join(str(r) for r in run_stores())
    raise ValueError(f"unknown run {name!r}: not a folder, nor a run hash in {where}")


def table_specs(table: str, profile: str) -> list:
    """The runs of ``table`` (an experiment, ``budgets`` or ``learner_check``) in ``profile``."""
    from rgsc.experiments import plan, profiles

    if table == "budgets":
        return plan.budget_specs(profile)
    if table == "learner_check":
        return plan.learner_check_specs(profile)
    if table not in profiles.EXPERIMENTS:
        known = ", ".join([*profiles.EXPERIMENTS, *EXTRA_TABLES])
        raise ValueError(f"unknown table {table!r} (known: {known})")
    return plan.experiment_specs(table, profile)


def method_of(spec: Any, table: str) -> str:
    """A run's column: a learner-check arm, a variant name (``rgsc_eta1``) or its method."""
    from rgsc.experiments.profiles import column_of, learner_arm_of

    if table == "learner_check":
        return learner_arm_of(spec) or spec.method
    return column_of(spec)


def train_setting(spec: Any) -> str:
    """``mass=10``, ``cart_mass=1,pole_mass=0.1`` for a fixed run; a curriculum's settings."""
    return ",".join(f"{k}={'/'.join(f'{v:g}' for v in vs)}" for k, vs in spec.variables)


def parse_setting(text: str | Sequence[str]) -> dict[str, float]:
    """``"mass=10"`` or ``"cart_mass=1,pole_mass=0.1"`` (or a list of such) as a dict;
    ``ValueError`` naming a malformed item."""
    items = [text] if isinstance(text, str) else list(text)
    out: dict[str, float] = {}
    for item in (i.strip() for chunk in items for i in chunk.split(",")):
        if not item:
            continue
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise ValueError(f"expected NAME=VALUE, got {item!r}")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ValueError(f"value of {name!r} is not a number: {value!r}") from None
    return out


def list_runs(profile: str = "paper", table: str | None = None, store: Path | None = None):
    """One row per run of ``profile`` (of ``table``, or of every table): hash, the tables it
    belongs to, env, method, training setting, seed, and whether it is finished and has a saved
    policy in ``store`` (default :func:`rgsc.paths.report_store`)."""
    import pandas as pd

    from rgsc.experiments.profiles import EXPERIMENTS, get_profile
    from rgsc.paths import report_store

    get_profile(profile)
    root = Path(store) if store is not None else report_store(profile)
    names = [table] if table else [*EXPERIMENTS, *EXTRA_TABLES]
    rows: dict[str, dict[str, Any]] = {}
    for name in names:
        for s in table_specs(name, profile):
            row = rows.get(s.hash)
            if row is not None:
                row["tables"] += f",{name}"
                continue
            run = root / s.hash
            rows[s.hash] = {
                "hash": s.hash,
                "tables": name,
                "env": s.env_id.removeprefix("rgsc/"),
                "method": method_of(s, name),
                "train": train_setting(s),
                "seed": s.seed,
                "done": (run / "DONE").is_file(),
                "policy": has_policy(run),
            }
    cols = ["hash", "tables", "env", "method", "train", "seed", "done", "policy"]
    return pd.DataFrame(list(rows.values()), columns=cols)


def select_run(
    table: str,
    *,
    profile: str = "paper",
    train: Mapping[str, float] | None = None,
    method: str | None = None,
    seed: int = 0,
    store: Path | None = None,
) -> Path:
    """The run folder of ``table``'s run with this training setting (grids), method (method
    tables) and seed, in ``store`` (default the profile's :func:`rgsc.paths.report_store`).
    ``ValueError`` naming the bad choice when there is no such run (nothing is trained)."""
    from rgsc.experiments.profiles import get_profile
    from rgsc.paths import report_store

    get_profile(profile)
    specs = table_specs(table, profile)
    methods = sorted({method_of(s, table) for s in specs})
    method = method or ("fixed" if "fixed" in methods else None)
    if method not in methods:
        raise ValueError(f"unknown method {method!r} for {table} (known: {', '.join(methods)})")
    specs = [s for s in specs if method_of(s, table) == method]
    if train:
        env_id = specs[0].env_id
        want = check_physics(env_id, train)
        settings = sorted({train_setting(s) for s in specs})
        specs = [s for s in specs if {k: v[0] for k, v in s.variables if len(v) == 1} == want]
        if not specs:
            shown = ",".join(f"{k}={v:g}" for k, v in want.items())
            raise ValueError(f"no {table} run trained on {shown!r} (known: {'; '.join(settings)})")
    elif method == "fixed" and len({train_setting(s) for s in specs}) > 1:
        raise ValueError(f"{table}: say which training setting (--train NAME=VALUE)")
    seeds = sorted({s.seed for s in specs})
    specs = [s for s in specs if s.seed == seed]
    if not specs:
        raise ValueError(f"no {table} {method} run with seed {seed!r} (known: {seeds})")
    root = Path(store) if store is not None else report_store(profile)
    run = root / specs[0].hash
    if not (run / "DONE").is_file():
        raise ValueError(f"run {specs[0].hash} ({table}, seed {seed}) is not finished in {root}")
    return run


def load_run(run: Path):
    """(policy, spec dict) of a run folder; ``ValueError`` when it has no saved policy."""
    import json

    from rgsc.agents import load_policy

    if not has_policy(run):
        raise ValueError(f"run {run.name!r} has no saved policy (in {run})")
    spec_path = run / "spec.json"
    spec = json.loads(spec_path.read_text()) if spec_path.is_file() else {}
    policy = load_policy(run)
    spec.setdefault("env_id", policy.metadata.get("env_id"))
    if spec.get("env_id") not in ENVS:
        raise ValueError(f"run {run.name!r}: unknown env {spec.get('env_id')!r}")
    return policy, spec
