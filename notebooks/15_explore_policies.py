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
# # Policy explorer — watch a saved policy, and see why the protocol passes or fails it
#
# Not in the paper. One saved actor (the paper profile keeps every run's,
# `data/runs/paper/<hash>/policy/`) on one test setting: its episode, drawn by the env's own
# renderer, and the quantity the test protocol reads, the deviation from upright, from each of
# the protocol's 6 test starts, for the printed 300 steps and for the longer episode of
# `rgsc.protocols.feasible_T` (600 on gym). The grey band is the protocol's window (the last
# 100 steps), the dashed line its 15° threshold: a trial passes a test mass when the mean of
# the 6 window maxima is below it. By default, Table 1's run trained on mass 10 (seed 0) on
# test mass 10, which swings up too slowly for 300 steps from some starts and balances from
# every start by step 500. Where the store keeps no saved actor for the choice (the quick
# profile keeps none), the reference controller (`rgsc.controllers`) plays instead, and the
# page says so. The command line does the same: `rgsc runs`, `rgsc play`.
#
# **The explorer's parameters** (beside the standard ones below): `table`, `trained_on` (a
# grid's training setting) or `method` (a method table's column), `seed`, `test_physics`,
# `steps`, `episode`. Open in JupyterLab with ipywidgets installed, the last cell adds
# controls for them.
#
# **Parameters** (papermill; `rgsc report --profile P` runs every notebook in order):
# `profile` (smoke, quick, paper), `runs_dir` (the run store), `results_dir`, `figures_dir`,
# and `train` (set it by hand to train missing runs first; finished runs are reused). Reports
# never train: `rgsc run` does, and `make reproduce` calls it before the notebooks. Opened as
# it is (JupyterLab's Run All), a notebook trains nothing: it shows the committed records,
# `paper`'s once all its runs are in, else `quick`'s. Every number below is read from the run
# store, written by the project's own training; the paper's numbers come from `data/paper/`.
#
# **Editing.** This notebook is kept as text too, in `notebooks/15_explore_policies.py`
# (jupytext's percent format), the file to read and diff in review. Edit either one:
# JupyterLab (`make lab`) saves both, and after an edit elsewhere `make sync-notebooks` brings
# the other up to date. While the two differ, the tests fail and `rgsc report` refuses to run.

# %% tags=["parameters"]
profile: str = ""  # smoke, quick or paper; empty: paper once its records are all in, else quick
runs_dir: str = ""  # run store; empty: $RGSC_RUNS, else data/runs/<profile>/ (committed)
results_dir: str = ""  # CSV outputs; empty: data/results/<profile>/ (smoke's: build/smoke/)
figures_dir: str = ""  # PNG and SVG outputs; empty: figures/<profile>/ (smoke's: build/smoke/)
train: bool = False  # True: first train the runs this notebook needs (finished runs are reused)
table: str = "table1"  # whose run plays: table1..table7, fig1, fig6, ablation_k, budgets, ...
trained_on: str = "mass=10"  # with method fixed: the training setting of a grid run
method: str = "fixed"  # or a column of a method table: rgsc, joint, per, td, rgsc_eta1, ...
seed: int = 0  # the training seed of the run (its trial)
test_physics: str = "mass=10"  # the test setting; empty: the training setting of the run
steps: int = 0  # steps of the animated episode; 0: the longer T (gym 600, pymunk 800)
episode: int = 0  # which of the 6 test starts of the protocol the episode starts from

# %%
from rgsc.reporting import ReportContext, explore

ctx = ReportContext.create(
    profile, runs_dir=runs_dir, results_dir=results_dir, figures_dir=figures_dir,
    experiments=[table],
)
ctx

# %% [markdown]
# ## The run

# %%
ex = explore.explore(
    ctx, table, trained_on, method, seed, test_physics, steps, episode
)
ex

# %% [markdown]
# ## The episode (also `explore_policy.gif` under the figures folder)

# %%
ex.animation()

# %% [markdown]
# ## Why it passes or fails
#
# The deviation from upright from each test start, for 300 steps (the printed protocol) and
# for the longer T; the animated start in red. Below: each start's maximum over the window,
# their mean and the verdict.

# %%
ex.figure()

# %%
ex.summary()

# %% [markdown]
# ## Controls (JupyterLab with ipywidgets)

# %%
explore.controls(
    ctx, table, trained_on=trained_on, method=method, seed=seed,
    test_physics=test_physics, steps=steps, episode=episode,
)
