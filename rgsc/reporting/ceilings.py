"""The ceilings beside the tables: the reference controller's metric per test setting
(:mod:`rgsc.controllers`), and on the pendulums its ceiling under random start states
(:mod:`rgsc.reporting.random_ceiling`)."""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path

import pandas as pd

from rgsc.controllers.ceiling import ceiling_rows
from rgsc.experiments.profiles import Experiment, get_profile
from rgsc.files import atomic_write_text
from rgsc.names import setting_label
from rgsc.reporting import build_cache
from rgsc.reporting.context import ReportContext
from rgsc.reporting.labels import AVG, CEILING_MET, CEILING_OPEN, setting_labels

#: The code a reference controller's ceiling depends on: a change to any of it is a new cache
#: entry (:mod:`rgsc.reporting.build_cache`).
CEILING_CODE = ("rgsc/controllers", "rgsc/envs", "rgsc/evaluation.py", "rgsc/rollout.py")


@lru_cache(maxsize=32)
def _ceiling_cached(env_id: str, tests: tuple, n_episodes: int) -> tuple[tuple[str, str, float]]:
    """The rows once per code version and machine, not once per notebook kernel: the reference
    controllers plan every step in Python, and several notebooks show each env's ceiling."""

    def compute() -> list[tuple[str, str, float]]:
        rows = ceiling_rows(env_id, [dict(t) for t in tests], n_episodes=n_episodes)
        return [(setting_label(r["test"]), str(r["metric"]), float(r["value"])) for r in rows]

    def write(path: Path, rows: list) -> None:
        atomic_write_text(path, json.dumps(rows))  # floats as repr: read back to the bit

    def read(path: Path) -> tuple[tuple[str, str, float]]:
        return tuple((label, metric, float(v)) for label, metric, v in json.loads(path.read_text()))

    path = build_cache.entry("ceilings", [env_id, tests, n_episodes], CEILING_CODE)
    return build_cache.computed_once(path, compute, write, read)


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
