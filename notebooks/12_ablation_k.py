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
# # K ablation — RGSC with one initial state per bandit step (pendulum)
#
# Not in the paper, which gives no K (Algorithm 1's initial states per bandit step;
# `docs/decisions.md`). RGSC with K = 1 beside the profile's K (3; smoke's 2) on the gym
# pendulum, Table 3's training and test masses, at the same training budget in episodes: K = 1
# takes K times as many bandit steps, each payoff measured from one initial state. The
# profile's-K column is Table 3's RGSC runs themselves. Per K: the success rate per test mass
# and its average, each with a bootstrap 95% interval over trials; the difference of the
# averages with its interval; and the compute, in env steps (the curriculum's evaluation
# episodes included) and seconds, from each run's `timings.json` and `curriculum.json`. Until
# every run is finished, the report shows how many are, and no numbers.
#
# **Parameters** (papermill; `rgsc report --profile P` runs every notebook in order):
# `profile` (smoke, quick, paper), `runs_dir` (the run store), `results_dir`, `figures_dir`,
# and `train` (set it by hand to train missing runs first; finished runs are reused). Reports
# never train: `rgsc run` does, and `make reproduce` calls it before the notebooks. Opened as
# it is (JupyterLab's Run All), a notebook trains nothing: it shows the committed records,
# `paper`'s once all its runs are in, else `quick`'s. Every number below is read from the run
# store, written by the project's own training; the paper's numbers come from `data/paper/`.
#
# **Editing.** This notebook is kept as text too, in `notebooks/12_ablation_k.py` (jupytext's
# percent format), the file to read and diff in review. Edit either one: JupyterLab
# (`make lab`) saves both, and after an edit elsewhere `make sync-notebooks` brings the other
# up to date. While the two differ, the tests fail and `rgsc report` refuses to run.

# %% tags=["parameters"]
profile: str = ""  # smoke, quick or paper; empty: paper once its records are all in, else quick
runs_dir: str = ""  # run store; empty: $RGSC_RUNS, else data/runs/<profile>/ (committed)
results_dir: str = ""  # CSV outputs; empty: data/results/<profile>/ (smoke's: build/smoke/)
figures_dir: str = ""  # PNG and SVG outputs; empty: figures/<profile>/ (smoke's: build/smoke/)
train: bool = False  # True: first train the runs this notebook needs (finished runs are reused)

# %%
from rgsc.reporting import ReportContext, ablation, figures
from rgsc.experiments import experiment_specs

ctx = ReportContext.create(
    profile, runs_dir=runs_dir, results_dir=results_dir, figures_dir=figures_dir,
    experiments=['ablation_k'],
)
ctx

# %% [markdown]
# ## Runs
#
# Finished of total. `rgsc run` trains the missing ones (with `train` set by hand, this
# notebook does first).

# %%
if train:
    ctx.sweep(experiment_specs("ablation_k", ctx.profile))
ctx.status("ablation_k")

# %% [markdown]
# ## Success per test mass, the averages and their difference, the compute
#
# The oracle (our Table 1 grid's best row) and the reference controller's ceiling stand beside
# the two K columns for scale.

# %%
report = ablation.ablation_report(ctx)
report

# %% [markdown]
# ## Save (CSV under the results folder)

# %%
report.save()

# %% [markdown]
# ## Figure (PNG and SVG under the figures folder)

# %%
figures.ablation_figure(report)
