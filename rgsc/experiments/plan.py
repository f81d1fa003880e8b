"""Which runs each experiment needs under a profile (:mod:`rgsc.experiments.profiles`): the
paper's tables and figures, the budget study and the learner check, as lists of
:class:`~rgsc.experiments.spec.RunSpec`.

    experiment_specs("table3", "paper")   # Table 3's runs, with the grid its oracle is from
    all_specs("quick")                    # every distinct run of every experiment
"""

from __future__ import annotations

from rgsc.experiments.profiles import (
    EXPERIMENTS,
    LEARNER_ARMS,
    LEARNER_CHECK_ENV,
    LEARNER_CHECK_SETTINGS,
    VARIANTS,
    Experiment,
    Probe,
    Profile,
    get_experiment,
    get_profile,
)
from rgsc.experiments.spec import RunSpec


def _variables(settings: list[dict[str, float]]) -> dict[str, list[float]]:
    """The per-variable value lists spanned by ``settings`` (sorted, unique)."""
    keys = sorted(settings[0])
    return {k: sorted({s[k] for s in settings}) for k in keys}


def _budget(env_id: str, profile: Profile) -> dict[str, int]:
    """:meth:`RunSpec.make`'s budget and checkpoint arguments for one env of a profile."""
    if env_id in profile.budget_steps:
        return {"budget_episodes": 0, "budget_steps": profile.budget_steps[env_id],
                "eval_every_steps": profile.eval_every_steps.get(env_id, 0)}  # fmt: skip
    return {"budget_episodes": profile.budget_episodes[env_id], "eval_every": profile.eval_every}


def grid_specs(exp: Experiment, profile: Profile) -> list[RunSpec]:
    """One ``fixed`` run per (train setting, trial)."""
    n = profile.trials[exp.name]
    assert isinstance(n, int)
    return [
        RunSpec.make(
            exp.env_id, "fixed", {k: [v] for k, v in s.items()}, seed=trial,
            test_settings=exp.test_settings, n_episodes=profile.eval_episodes[exp.env_id],
            **_budget(exp.env_id, profile),
        )
        for s in exp.train_settings
        for trial in range(n)
    ]  # fmt: skip


def columns(exp: Experiment, profile: Profile) -> list[str]:
    """A comparison's columns that have runs in ``profile`` (in the experiment's order)."""
    counts = profile.trials[exp.name]
    assert isinstance(counts, dict)
    return [m for m in exp.methods if counts.get(m, 0) > 0]


def method_specs(exp: Experiment, profile: Profile, column: str) -> list[RunSpec]:
    """The trials of one column (a method, or a :data:`VARIANTS` name) of a comparison."""
    counts = profile.trials[exp.name]
    assert isinstance(counts, dict)
    method, overrides = VARIANTS.get(column, (column, {}))
    agent = {"prioritized": True} if method == "per" else {}
    curriculum = {"K": profile.K, "eps": exp.eps_beta, "beta": exp.eps_beta, **overrides}
    return [
        RunSpec.make(
            exp.env_id, method, _variables(exp.train_settings), seed=trial,
            test_settings=exp.test_settings, n_episodes=profile.eval_episodes[exp.env_id],
            agent=agent, curriculum=curriculum if method in ("rgsc", "td") else None,
            **_budget(exp.env_id, profile),
        )
        for trial in range(counts.get(column, 0))
    ]  # fmt: skip


_SPECS: dict[tuple[str, int], tuple[Profile, tuple[RunSpec, ...]]] = {}


def experiment_specs(name: str, profile: str | Profile) -> list[RunSpec]:
    """Every run an experiment needs, including the grid its oracle comes from."""
    prof = get_profile(profile) if isinstance(profile, str) else profile
    # Reports ask for the same lists hundreds of times: made once per profile object (kept
    # in the entry, so its id is never reused) and handed out as a new list each time.
    key = (name, id(prof))
    if key not in _SPECS or _SPECS[key][0] is not prof:
        _SPECS[key] = (prof, tuple(_experiment_specs(name, prof)))
    return list(_SPECS[key][1])


def _experiment_specs(name: str, prof: Profile) -> list[RunSpec]:
    exp = get_experiment(name)
    if exp.kind == "grid":
        return grid_specs(exp, prof)
    if exp.kind == "methods":
        specs = experiment_specs(exp.grid, prof) if exp.grid else []
        for m in columns(exp, prof):
            specs += method_specs(exp, prof, m)
        return specs
    # curricula figures draw the first few runs of their column of the source comparison
    # (those after the figure named by ``after``: Figure 6 shows runs Figure 1 does not)
    src = get_experiment(exp.source)
    start = prof.figure_runs.get(exp.after, 0) if exp.after else 0
    return method_specs(src, prof, exp.methods[0])[
        start : start + prof.figure_runs.get(exp.name, 0)
    ]


def budget_specs(profile: str | Profile) -> list[RunSpec]:
    """The runs of a profile's budget study: every probed setting × seed, probe by probe.

    Each run trains a light or a heavy setting to about twice the budget in question, with
    the whole test grid of its env evaluated at regular checkpoints, so the curves show where
    learning has plateaued (``figures/<profile>/budgets.png``, ``docs/decisions.md``).
    """
    prof = get_profile(profile) if isinstance(profile, str) else profile
    return [s for p in prof.budget_study for s in probe_specs(p, prof)]


def probe_specs(p: Probe, prof: Profile) -> list[RunSpec]:
    """The runs of one probe of ``prof``'s budget study."""
    if p.budget_steps:
        budget = {"budget_episodes": 0, "budget_steps": p.budget_steps,
                  "eval_every_steps": p.every}  # fmt: skip
    else:
        budget = {"budget_episodes": p.budget_episodes, "eval_every": p.every}
    return [
        RunSpec.make(
            p.env_id, "fixed", {k: [v] for k, v in setting}, seed=seed,
            test_settings=EXPERIMENTS[p.grid].test_settings,
            n_episodes=prof.eval_episodes[p.env_id], **budget,
        )
        for setting in p.settings
        for seed in p.seeds
    ]  # fmt: skip


def all_specs(profile: str | Profile) -> list[RunSpec]:
    """Every distinct run of every experiment (shared runs, e.g. a grid and its oracle, once)."""
    seen: dict[str, RunSpec] = {}
    for name in EXPERIMENTS:
        for s in experiment_specs(name, profile):
            seen.setdefault(s.hash, s)
    return list(seen.values())


def learner_check_specs(profile: str | Profile, arm: str | None = None) -> list[RunSpec]:
    """The learner check's runs (every arm, or one): arm × setting × seed, each a ``fixed``
    run with Table 7's budget, checkpoints and test settings."""
    prof = get_profile(profile) if isinstance(profile, str) else profile
    arms = [a for a in LEARNER_ARMS if arm is None or a.name == arm]
    if not arms:
        known = ", ".join(a.name for a in LEARNER_ARMS)
        raise ValueError(f"unknown learner-check arm {arm!r} (known: {known})")
    grid = EXPERIMENTS["table7"]
    return [
        RunSpec.make(
            LEARNER_CHECK_ENV, "fixed", {k: [v] for k, v in s.items()}, seed=seed,
            test_settings=grid.test_settings, n_episodes=prof.eval_episodes[LEARNER_CHECK_ENV],
            agent=dict(a.agent), learner=a.learner, **_budget(LEARNER_CHECK_ENV, prof),
        )
        for a in arms
        for s in LEARNER_CHECK_SETTINGS
        for seed in range(prof.learner_check_seeds)
    ]  # fmt: skip
