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
# # Table 1 — gym pendulum, train × test mass
#
# > *Table 1: OpenAI-Gym Pendulum policy success rate (higher is better). We evaluate multiple
# > policies trained and tested on different OpenAI-Gym Pendulum-v0 environment settings. Rows
# > represent performance for policies trained on a specific mass, columns correspond to
# > specific test masses. Success rate is computed as the fraction of 8 trials with an average
# > maximum deviation of less than 15 degrees, over 6 tests per test mass per trial, from the
# > vertical steady point over the last 100 steps of a 300-step episode. Darker shading
# > indicates worse performance.*
#
# Our train setting × test setting grid, each row's average, and a `ceiling` row, beside the
# paper's Table 1 and the difference (ours − paper), shaded like the paper (darker is worse).
# The ceiling is the reference controller of `rgsc.controllers` on the same test protocol,
# when that module is available. Beside it, the ceiling under random start states
# (`rgsc.reporting.random_ceiling`): over random draws of as many starts as the protocol's,
# the fraction of draws the reference controller meets (*met*) and, on gym, which has a bound,
# the fraction no controller is excluded from (*not excluded*); the truth lies between.
#
# **Parameters** (papermill; `rgsc report --profile P` runs every notebook in order):
# `profile` (smoke, quick, paper), `runs_dir` (the run store), `results_dir`, `figures_dir`,
# and `train` (set it by hand to train missing runs first; finished runs are reused). Reports
# never train: `rgsc run` does, and `make reproduce` calls it before the notebooks. Opened as
# it is (JupyterLab's Run All), a notebook trains nothing: it shows the committed records,
# `paper`'s once all its runs are in, else `quick`'s. Every number below is read from the run
# store, written by the project's own training; the paper's numbers come from `data/paper/`.
#
# **Editing.** This notebook is kept as text too, in `notebooks/01_table1_gym_pendulum.py`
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
from rgsc.reporting import ReportContext, claims, figures, tables
from rgsc.experiments import experiment_specs

ctx = ReportContext.create(
    profile, runs_dir=runs_dir, results_dir=results_dir, figures_dir=figures_dir,
    experiments=['table1'],
)
ctx

# %% [markdown]
# ## Runs
#
# Finished of total. `rgsc run` trains the missing ones (with `train` set by hand, this
# notebook does first).

# %%
if train:
    ctx.sweep(experiment_specs("table1", ctx.profile))
ctx.status("table1")

# %% [markdown]
# ## Table 1: ours beside the paper's
#
# Below the tables: a bootstrap 95% interval over trials of each row's (or method's) average
# over test settings.

# %%
report = tables.grid_report("table1", ctx)
report

# %% [markdown]
# ## The paper's claims on this table
#
# Verdicts by the rules of `rgsc.reporting.claims` (`docs/decisions.md`, "Claims"); `paper` is
# the same statistic on the paper's own table. The summary notebook has every claim.

# %%
claims.style_claims(claims.claims_for("table1", ctx))

# %% [markdown]
# ## Save (CSV under the results folder)

# %%
report.save()

# %% [markdown]
# ## Figures (PNG and SVG under the figures folder)

# %%
figures.table_figure(report)

# %%
figures.learning_curves("table1", ctx)

# %%
figures.checkpoint_curves("table1", ctx)
