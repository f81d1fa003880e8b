"""The ceilings beside the tables: the reference controller's metric per test setting
(:mod:`rgsc.controllers`), and on the pendulums its ceiling under random start states
(:mod:`rgsc.reporting.random_ceiling`)."""

from __future__ import annotations

import hashlib
import json
from functools import lru_cache
from importlib import metadata
from pathlib import Path

import pandas as pd

from rgsc.controllers.ceiling import ceiling_rows
from rgsc.experiments.profiles import Experiment, get_profile
from rgsc.files import atomic_write_text, locked
from rgsc.machine import machine_info
from rgsc.names import setting_label
from rgsc.paths import ROOT, cache_dir
from rgsc.reporting.context import ReportContext
from rgsc.reporting.labels import AVG, CEILING_MET, CEILING_OPEN, setting_labels

#: The code a reference controller's ceiling depends on: a change to any of it is a new cache
#: entry (:func:`code_fingerprint`).
CEILING_CODE = ("rgsc/controllers", "rgsc/envs", "rgsc/evaluation.py", "rgsc/rollout.py")


@lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """A hash of :data:`CEILING_CODE`'s sources, the numerical libraries' versions and the CPU
    model: what the ceilings' bits depend on."""
    h = hashlib.sha256()
    for part in CEILING_CODE:
        path = ROOT / part
        for f in sorted(path.rglob("*.py")) if path.is_dir() else [path]:
            h.update(f.relative_to(ROOT).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    for lib in ("numpy", "pymunk", "gymnasium"):
        h.update(f"{lib}=={metadata.version(lib)}\0".encode())
    h.update(str(machine_info()["cpu"]).encode())
    return h.hexdigest()[:16]


def _cache_path(env_id: str, tests: tuple, n_episodes: int) -> Path:
    key = json.dumps([env_id, tests, n_episodes, code_fingerprint()])
    return cache_dir() / "ceilings" / f"{hashlib.sha256(key.encode()).hexdigest()[:20]}.json"


@lru_cache(maxsize=32)
def _ceiling_cached(env_id: str, tests: tuple, n_episodes: int) -> tuple[tuple[str, str, float]]:
    """The rows once per code version and machine, not once per notebook kernel: the reference
    controllers plan every step in Python, and several notebooks show each env's ceiling."""
    path = _cache_path(env_id, tests, n_episodes)
    if not path.is_file():
        path.parent.mkdir(parents=True, exist_ok=True)
        # One kernel computes a ceiling while the others that need it wait for its file: on
        # a fresh clone two notebooks run at once, and the pymunk pendulum's takes seconds.
        with locked(path.with_suffix(".lock")):
            if not path.is_file():
                rows = ceiling_rows(env_id, [dict(t) for t in tests], n_episodes=n_episodes)
                out = [
                    (setting_label(r["test"]), str(r["metric"]), float(r["value"])) for r in rows
                ]
                atomic_write_text(path, json.dumps(out))  # floats as repr: read back to the bit
    return tuple((label, metric, float(v)) for label, metric, v in json.loads(path.read_text()))


def ceiling_values(exp: Experiment, profile: str) -> tuple[pd.Series, str]:
    """The reference controller's metric per test setting (and ``Avg``), and a status line.

    Evaluated with the profile's test protocol (same test settings and episode count).
    """
    n = get_profile(profile).eval_episodes[exp.env_id]
    tests = tuple(tuple(sorted(s.items())) for s in exp.test_settings)
    rows = _ceiling_cached(exp.env_id, tests, n)
    values = {label: v for label, metric, v in rows if metric == exp.metric}
    s = pd.Series(values, dtype=float).reindex(setting_labels(exp.test_settings))
    s[AVG] = s.mean()
    return s, f"ceiling: rgsc.controllers reference controller, {n} episodes per test setting"


def random_ceiling_values(exp: Experiment, ctx: ReportContext) -> tuple[dict[str, pd.Series], str]:
    """The pendulums' random-start ceiling per test setting (and ``Avg``), by row name
    (:data:`CEILING_MET`, and on gym, which has a bound, :data:`CEILING_OPEN`), and a status
    line; nothing for other envs."""
    from rgsc.reporting import random_ceiling as rc

    engine = next((e for e, (env, _) in rc.ENGINES.items() if env == exp.env_id), None)
    if engine is None:
        return {}, ""
    df = rc.random_start_ceiling(ctx, engine)
    labels = [setting_label({"mass": m}) for m in df["mass"]]
    wanted = {CEILING_MET: "p_met"} | ({CEILING_OPEN: "p_not_excluded"} if engine == "gym" else {})
    out = {}
    for row, col in wanted.items():
        s = pd.Series(df[col].to_numpy(dtype=float), index=labels).reindex(
            setting_labels(exp.test_settings)
        )
        s[AVG] = s.mean()
        out[row] = s
    r = df.iloc[0]
    bound = "" if engine == "gym" else "; no bound for this engine, so nothing is excluded"
    status = (
        f"random-start ceiling: {int(r['n_starts'])} random starts per test mass, "
        f"{int(r['n_draws'])} resampled draws of {int(r['n_episodes'])}; met = the reference "
        f"controller meets the protocol, not excluded = the bound allows it{bound}"
    )
    return out, status
