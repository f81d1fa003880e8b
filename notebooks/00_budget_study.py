# ---
# jupyter:
#   jupytext:
#     notebook_metadata_filter: -jupytext.text_representation.jupytext_version
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#   kernelspec:
#     display_name: Python (rgsc)
#     language: python
#     name: rgsc
# ---

# %% [markdown]
# # Budget study — where each env's test curves plateau
#
# The profile's training budgets are read off these curves, not argued: two seeds of a light
# and a heavy training setting per env, trained to about twice the budget in question, with
# the env's whole test grid evaluated at regular checkpoints (`budget_study` in
# `rgsc/experiments/profiles.py`). The plateau rule is in `rgsc.reporting.budgets` and
# `docs/decisions.md`; the cost table times the profile's budgets by the rates these runs
# measured. A profile without a study (quick) shows nothing here.
#
# **Parameters** (papermill; `rgsc report --profile P` runs every notebook in order):
# `profile` (smoke, quick, paper), `runs_dir` (the run store), `results_dir`, `figures_dir`,
# and `train` (set it by hand to train missing runs first; finished runs are reused). Reports
# never train: `rgsc run` does, and `make reproduce` calls it before the notebooks. Opened as
# it is (JupyterLab's Run All), a notebook trains nothing: it shows the committed records,
# `paper`'s once all its runs are in, else `quick`'s. Every number below is read from the run
# store, written by the project's own training; the paper's numbers come from `data/paper/`.
#
# **Editing.** This notebook is kept as text too, in `notebooks/00_budget_study.py`
# (jupytext's percent format), the file to read and diff in review. Edit either one:
# JupyterLab (`make lab`) saves both, and after an edit elsewhere `make sync-notebooks` brings
# the other up to date. While the two differ, the tests fail and `rgsc report` refuses to run.

# %% tags=["parameters"]
profile: str = ""  # smoke, quick or paper; empty: paper once its records are all in, else quick
runs_dir: str = ""  # run store; empty: $RGSC_RUNS, else data/runs/<profile>/ (committed)
results_dir: str = ""  # CSV outputs; empty: data/results/<profile>/ (smoke's: build/smoke/)
figures_dir: str = ""  # PNG and SVG outputs; empty: figures/<profile>/ (smoke's: build/smoke/)
train: bool = False  # True: first train the runs this notebook needs (finished runs are reused)

# %%
from rgsc.reporting import ReportContext, budget_figures, budgets
from rgsc.experiments import budget_specs

ctx = ReportContext.create(
    profile, runs_dir=runs_dir, results_dir=results_dir, figures_dir=figures_dir,
    experiments=[],
)
ctx
study = budget_specs(ctx.profile)
print(f"{len(study)} runs in the study")

# %% [markdown]
# ## Runs

# %%
if train and study:
    ctx.sweep(study)

# %% [markdown]
# ## Checkpoints (tidy) and where they plateau

# %%
frame = budgets.budget_frame(ctx)
plateau = budgets.plateau_table(frame)
plateau

# %% [markdown]
# ## The budget the rule gives, beside the profile's
#
# 1.5 × (`MARGIN`) the latest plateau step of the probed settings that learn, rounded up to a
# whole checkpoint spacing (`rgsc.reporting.budgets.suggested_budgets`). Where the profile has
# an affordable cap (`budget_cap`) and the rule asks for more, the budget stays at the cap and
# `settles_within_cap` is False.

# %%
suggested = budgets.suggested_budgets(plateau, ctx)
suggested

# %% [markdown]
# ## Measured cost, and the profile's cost at its budgets

# %%
cost = budgets.cost_table(ctx)
cost

# %% [markdown]
# ## Save

# %%
if study:
    ctx.save_table(frame, "budget_checkpoints", index=False)
    ctx.save_table(plateau, "budget_plateau", index=False)
    ctx.save_table(suggested, "budget_suggested", index=False)
    ctx.save_table(cost, "budget_cost", index=False)

# %% [markdown]
# ## Every test setting against env steps

# %%
if study:
    budget_figures.budget_figure(ctx, frame)

# %% [markdown]
# ## Mean over test settings, each seed

# %%
if study:
    budget_figures.budget_mean_figure(ctx, frame)
