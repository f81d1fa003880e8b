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
# # RGSC for any agent — Stable-Baselines3's SAC and PPO, against joint sampling
#
# RGSC outside rgsc's own DDPG: `rgsc.integrations` wraps any Gymnasium env
# (`CurriculumWrapper`: the curriculum's setting at every reset) and runs Algorithm 1 around
# `model.learn` (`RGSCCallback`). Two tasks, each with RGSC and with joint (uniform) sampling:
# SB3's **SAC** on `rgsc/Pendulum-v0` over the five training masses, scored with Table 1's
# protocol (10 test masses, success rate over trials); and SB3's **PPO** on Gymnasium's own
# `CartPole-v1`, an env rgsc did not write, its pole mass set through a setter of a few lines
# (`set_cartpole_pole_mass`). The sizes of each profile are the table
# `rgsc.experiments.sb3_study.SIZES`; `smoke` only checks the plumbing.
#
# These runs are not in the run store: each finished run is one JSON record under
# `<results>/sb3_runs/`. Opened as it is, the notebook trains nothing and shows the records it
# finds; **`rgsc run sb3 --profile P`** trains the missing ones (Stable-Baselines3 needed:
# `pip install rgsc[sb3]`).
#
# **Parameters** (papermill; `rgsc report --profile P` runs every notebook in order):
# `profile` (smoke, quick, paper), `runs_dir` (the run store), `results_dir`, `figures_dir`,
# and `train` (set it by hand to train missing runs first; finished runs are reused). Reports
# never train: `rgsc run` does, and `make reproduce` calls it before the notebooks. Opened as
# it is (JupyterLab's Run All), a notebook trains nothing: it shows the committed records,
# `paper`'s once all its runs are in, else `quick`'s. Every number below is read from the run
# store, written by the project's own training; the paper's numbers come from `data/paper/`.
#
# **Editing.** This notebook is kept as text too, in `notebooks/10_sb3_integration.py`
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
from rgsc.reporting import ReportContext
from rgsc.reporting import sb3_study as study

ctx = ReportContext.create(
    profile, runs_dir=runs_dir, results_dir=results_dir, figures_dir=figures_dir,
    experiments=["table3"],
)
ctx

# %% [markdown]
# ## Sizes (this profile)

# %%
study.sizes_frame(ctx.profile)

# %% [markdown]
# ## Runs
#
# The profile's records in `<results>/sb3_runs/` (with `train` set by hand, the missing ones
# train first; where the profile has none, `quick`'s committed runs are shown, labelled as
# such).

# %%
runs = study.sb3_study(ctx, train=train)
runs.status()

# %% [markdown]
# ## Pendulum (SAC): success rate per test mass, Table 1's protocol
#
# The fraction of trials whose policy keeps the pendulum within 15° of upright over the last
# 100 of 300 steps (mean over the test episodes), per test mass. A task's tables show numbers
# once all of its runs are finished.

# %%
runs.table("pendulum")

# %% [markdown]
# Each method's Avg with a bootstrap 95% interval over trials (each trial's success rate over
# the test masses):

# %%
runs.intervals("pendulum")

# %%
runs.table("pendulum", "mean_return")

# %% [markdown]
# ## CartPole-v1 (PPO): success rate per test pole mass
#
# A trial succeeds when every test episode lasts the full 500 steps.

# %%
runs.table("cartpole")

# %%
runs.intervals("cartpole")

# %%
runs.table("cartpole", "mean_return")

# %% [markdown]
# ## Save (CSV under the results folder)

# %%
if runs:
    runs.save()

# %% [markdown]
# ## The RGSC curricula
#
# Figure 1's heatmap of every RGSC run: the probability the bandit gave each training setting
# (rows) at each bandit step (columns).

# %%
if runs:
    runs.heatmaps()
