"""The budget study read back: test curves against env steps, where they plateau, and cost.

* :func:`budget_frame` — the study's checkpoint evaluations, tidy, with each checkpoint's
  nominal env step (step-spaced checkpoints land a few steps past their mark).
* :func:`plateau_table` — per env and probed setting: the level the test metric settles at in
  the study's second half, and the first checkpoint from which it stays there.
* :func:`suggested_budgets` — the budget the rule gives each env, beside the profile's.
* :func:`cost_table` — measured seconds per training env step and per checkpoint, per env,
  and what every experiment of the profile costs at its budgets.
* the figures, ``budgets.png`` and ``budgets_mean.png``: :mod:`rgsc.reporting.budget_figures`.

The rule that turns the curves into a budget is written out in ``docs/decisions.md``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from rgsc.envs import ENVS
from rgsc.experiments.plan import budget_specs, experiment_specs, probe_specs
from rgsc.experiments.profiles import EXPERIMENTS, Probe, get_profile
from rgsc.experiments.results import HIGHER_IS_BETTER
from rgsc.reporting.context import ReportContext

#: The smoothing window (checkpoints) and tolerance of the plateau rule.
WINDOW = 3
TOLERANCE = 0.1
PLATEAU_COLUMNS = ["env_id", "train", "metric", "seeds", "checkpoints", "last_step", "level",
                   "first_value", "best_value", "plateau_step", "learns"]  # fmt: skip
SUGGESTED_COLUMNS = ["env_id", "unit", "plateau_step", "suggested", "learning_settings",
                     "settles_in_study", "twice_checked", "cap", "settles_within_cap", "budget",
                     "profile"]  # fmt: skip
#: A budget is this many times the slowest probed setting's plateau step: the probes are fixed
#: settings, while joint sampling and the curricula spread the same budget over 5–12.
MARGIN = 1.5


def _length(p: Probe) -> int:
    return p.budget_steps or p.budget_episodes


def active_probes(ctx: ReportContext) -> list[Probe]:
    """One probe per env, in the study's order: the longest whose runs are all finished, else
    the env's first. A longer probe of the same settings supersedes a shorter one only once
    it is complete, so a curve never mixes seeds trained to different lengths."""
    prof = get_profile(ctx.profile)
    done = ctx.store.done_hashes()
    out: dict[str, Probe] = {}
    for p in prof.budget_study:
        complete = all(s.hash in done for s in probe_specs(p, prof))
        if p.env_id not in out or (complete and _length(p) > _length(out[p.env_id])):
            out[p.env_id] = p
    return list(out.values())


def _probe_of(env_id: str, ctx: ReportContext) -> Probe:
    return next(p for p in active_probes(ctx) if p.env_id == env_id)


def budget_frame(ctx: ReportContext) -> pd.DataFrame:
    """Checkpoint rows of the study's finished runs, of each env's active probe
    (:func:`active_probes`): env, train, trial, test, metric, value, ``env_step`` (as
    evaluated) and ``step`` (the checkpoint's nominal env step)."""
    done = ctx.store.done_hashes()
    prof = get_profile(ctx.profile)
    frames = []
    for spec in (s for p in active_probes(ctx) for s in probe_specs(p, prof)):
        if spec.hash not in done or not ctx.store.has(spec, "checkpoints.csv"):
            continue
        ck = ctx.store.load_csv(spec, "checkpoints.csv")
        every = spec.eval.every_steps
        # Steps-spaced checkpoints fire after the episode that crosses the mark.
        ck["step"] = (ck["env_step"] // every) * every if every else ck["env_step"]
        ck["env_id"] = spec.env_id
        frames.append(ck)
    cols = ["env_id", "train", "trial", "test", "metric", "value", "episode", "env_step", "step"]
    if not frames:
        return pd.DataFrame(columns=cols)
    return pd.concat(frames, ignore_index=True)[cols]


def _metric(env_id: str) -> str:
    return next(e.metric for e in EXPERIMENTS.values() if e.env_id == env_id)


def plateau_table(frame: pd.DataFrame) -> pd.DataFrame:
    """Per (env, probed setting): the plateau level and the first step that reaches it.

    The curve is the metric averaged over test settings and seeds at each checkpoint,
    smoothed over :data:`WINDOW` checkpoints (trailing). Its plateau *level* is its mean over
    the study's second half. The plateau *step* is the first checkpoint from which the
    smoothed curve stays within :data:`TOLERANCE` of that level (above it for success, below
    for error). ``learns`` is False where the curve never moves off its first checkpoint's
    value by more than the tolerance: no budget the study tried helps such a setting.
    """
    rows = []
    for (env_id, train), sub in frame.groupby(["env_id", "train"], sort=False):
        metric = _metric(env_id)
        sub = sub[sub["metric"] == metric]
        curve = sub.groupby("step")["value"].mean().sort_index()
        smooth = curve.rolling(WINDOW, min_periods=1).mean()
        steps = curve.index.to_numpy()
        half = steps > steps.max() / 2
        level = float(curve[half].mean())
        sign = 1.0 if HIGHER_IS_BETTER[metric] else -1.0
        ok = sign * (smooth.to_numpy() - level) >= -TOLERANCE
        # the first index from which every later point is ok
        bad = np.nonzero(~ok)[0]
        first = int(bad[-1] + 1) if len(bad) else 0
        rows.append(
            {
                "env_id": env_id,
                "train": train,
                "metric": metric,
                "seeds": int(sub["trial"].nunique()),
                "checkpoints": len(curve),
                "last_step": int(steps.max()),
                "level": level,
                "first_value": float(curve.iloc[0]),
                "best_value": float(curve.max() if sign > 0 else curve.min()),
                "plateau_step": int(steps[first]) if first < len(steps) else None,
                "learns": bool(np.abs(curve.to_numpy() - curve.iloc[0]).max() > TOLERANCE),
            }
        )
    return pd.DataFrame(rows, columns=PLATEAU_COLUMNS).astype({"plateau_step": "Int64"})


def suggested_budgets(plateau: pd.DataFrame, ctx: ReportContext) -> pd.DataFrame:
    """Per env, the budget the rule gives: :data:`MARGIN` × the latest plateau step of the
    probed settings that learn, rounded up to a whole checkpoint spacing. ``twice_checked``
    says whether the study trained to at least twice that budget; where it did not, the
    curves are flat from the plateau step to the study's end, but not for twice as long.

    ``settles_in_study`` is False where a setting that learns has no plateau step within
    the study (its smoothed curve leaves the level again at the end): the rule then asks for
    more than the study, and ``suggested`` is empty.

    ``unit`` says whether the profile counts that env in episodes or env steps; for
    episodes the steps are divided by the probes' steps per episode. ``cap`` is the
    profile's affordable maximum (:attr:`Profile.budget_cap`, empty where it has none);
    ``budget`` is what the rule gives within it (the cap, where the rule asks for more or
    for more than the study), and ``settles_within_cap`` is False where it asks for more.
    ``profile`` is the budget the profile has.
    """
    rows = []
    prof = get_profile(ctx.profile)
    for probe in active_probes(ctx):
        sub = plateau[(plateau["env_id"] == probe.env_id) & plateau["learns"]]
        unit = "env steps" if probe.budget_steps else "episodes"
        cap = prof.budget_cap.get(probe.env_id)
        row = {"env_id": probe.env_id, "unit": unit, "plateau_step": None, "suggested": None,
               "learning_settings": len(sub), "settles_in_study": False,
               "twice_checked": False, "cap": cap, "settles_within_cap": False,
               "budget": None}  # fmt: skip
        if sub.empty:  # nothing learns at any budget the study tried: no rule applies
            row["unit"] = ""
        elif sub["plateau_step"].isna().any():  # the rule asks for more than the study
            row["budget"] = cap
        else:
            latest = float(sub["plateau_step"].max())
            if probe.budget_steps:
                study, need = probe.budget_steps, MARGIN * latest
            else:
                study = probe.budget_episodes
                need = MARGIN * latest / _steps_per_episode(probe_specs(probe, prof), ctx)
            suggested = int(np.ceil(need / probe.every) * probe.every)
            row.update(plateau_step=int(latest), suggested=suggested, settles_in_study=True,
                       twice_checked=2 * suggested <= study,
                       settles_within_cap=cap is None or suggested <= cap,
                       budget=suggested if cap is None else min(suggested, cap))  # fmt: skip
        row["profile"] = prof.budget_steps.get(probe.env_id, prof.budget_episodes[probe.env_id])
        rows.append(row)
    whole = dict.fromkeys(["plateau_step", "suggested", "cap", "budget"], "Int64")
    return pd.DataFrame(rows, columns=SUGGESTED_COLUMNS).astype(whole)


def _steps_per_episode(specs, ctx: ReportContext) -> float:
    """Measured over the probes' finished runs; else the env's episode length."""
    done = ctx.store.done_hashes()
    tms = [ctx.store.load_json(s, "timings.json") for s in specs if s.hash in done]
    episodes = sum(t["episodes"] for t in tms)
    if episodes == 0:
        return float(ENVS[specs[0].env_id][1])
    return sum(t["env_steps"] for t in tms) / episodes


def cost_table(ctx: ReportContext) -> pd.DataFrame:
    """Measured cost per env (from the study's ``timings.json``) and per experiment.

    Per env: training seconds per env step, checkpoint seconds per checkpoint, and env steps
    per training episode, from the study's finished runs. Per experiment of the profile: its
    runs' training steps at the profile's budgets times that rate, plus their checkpoints
    (``worker_h``), and ``wall_h`` on 2 workers. The bandit methods' pre/post rollouts are
    not in it (a few percent of training in ``make bench``).
    """
    done = ctx.store.done_hashes()
    per_env: dict[str, dict[str, float]] = {}
    for spec in budget_specs(ctx.profile):
        if spec.hash not in done:
            continue
        tm = ctx.store.load_json(spec, "timings.json")
        n_ck = max(1, _n_checkpoints(spec, tm))
        acc = per_env.setdefault(spec.env_id, {"train_s": 0, "steps": 0, "ck_s": 0, "ck": 0,
                                               "episodes": 0, "runs": 0})  # fmt: skip
        acc["train_s"] += tm["train_s"]
        acc["steps"] += tm["env_steps"]
        acc["episodes"] += tm["episodes"]
        acc["ck_s"] += tm["checkpoint_eval_s"] + tm["final_eval_s"]
        acc["ck"] += n_ck + 1
        acc["runs"] += 1
    if not per_env:  # no finished study runs: no measured rates to price anything with
        return pd.DataFrame(columns=["what", "runs", "worker_h", "wall_h_2_workers"])
    rows = []
    for env_id, a in per_env.items():
        rows.append(
            {
                "what": env_id,
                "runs": int(a["runs"]),
                "s_per_step": a["train_s"] / a["steps"],
                "s_per_checkpoint": a["ck_s"] / a["ck"],
                "steps_per_episode": a["steps"] / a["episodes"],
                "worker_h": (a["train_s"] + a["ck_s"]) / 3600,
            }
        )
    prof = get_profile(ctx.profile)
    total = 0.0
    seen: set[str] = set()
    for name, exp in EXPERIMENTS.items():
        rate = per_env.get(exp.env_id)
        specs = experiment_specs(name, prof)
        if rate is None or not specs:
            continue
        secs = 0.0
        for s in specs:
            steps = s.budget_steps or s.budget_episodes * rate["steps"] / rate["episodes"]
            every_steps = s.eval.every_steps or (
                s.eval.every_episodes * rate["steps"] / rate["episodes"]
            )
            n_ck = int(steps // every_steps) + 1 if every_steps else 1
            cost = steps * rate["train_s"] / rate["steps"] + n_ck * rate["ck_s"] / rate["ck"]
            secs += cost
            if s.hash not in seen:
                seen.add(s.hash)
                total += cost
        rows.append({"what": name, "runs": len(specs), "worker_h": secs / 3600})
    rows.append({"what": "profile (each run once)", "runs": len(seen), "worker_h": total / 3600})
    out = pd.DataFrame(rows)
    out["wall_h_2_workers"] = out["worker_h"] / 2
    return out


def _n_checkpoints(spec, timings: dict) -> int:
    if spec.eval.every_steps:
        return int(timings["env_steps"] // spec.eval.every_steps)
    if spec.eval.every_episodes:
        return int(timings["episodes"] // spec.eval.every_episodes)
    return 0
