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
# # Figures 2–5 — the four environments
#
# > *Figure 2: Sample renders from Gym Pendulum-v0 (Left) Random Initialization, (Right)
# > Successful Completion* — *Figure 3: … Unity Pendulum* — *Figure 4: … Gym CartPole-v1* —
# > *Figure 5: … Unity Ball-pushing*
#
# Each env drawn by its own renderer (`render_mode="rgb_array"`) at the lightest and the
# heaviest setting of its training grid: the start of the protocol's first test episode, and
# its end under the env's reference controller (`rgsc.controllers`), whatever that end is
# (`rgsc.reporting.env_figures`). Nothing here reads the run store.
#
# **Parameters** (papermill; `rgsc report --profile P` runs every notebook in order):
# `profile` (smoke, quick, paper), `runs_dir` (the run store), `results_dir`, `figures_dir`,
# and `train` (set it by hand to train missing runs first; finished runs are reused). Reports
# never train: `rgsc run` does, and `make reproduce` calls it before the notebooks. Opened as
# it is (JupyterLab's Run All), a notebook trains nothing: it shows the committed records,
# `paper`'s once all its runs are in, else `quick`'s. Every number below is read from the run
# store, written by the project's own training; the paper's numbers come from `data/paper/`.
#
# **Editing.** This notebook is kept as text too, in `notebooks/11_environments_fig2_5.py`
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
from rgsc.reporting import ReportContext, env_figures

ctx = ReportContext.create(
    profile, runs_dir=runs_dir, results_dir=results_dir, figures_dir=figures_dir,
    experiments=[],
)
ctx

# %% [markdown]
# ## Figure 2: gym pendulum

# %%
env_figures.env_figure("fig2", ctx)

# %% [markdown]
# ## Figure 3: pymunk pendulum (for the paper's Unity pendulum)

# %%
env_figures.env_figure("fig3", ctx)

# %% [markdown]
# ## Figure 4: cart-pole

# %%
env_figures.env_figure("fig4", ctx)

# %% [markdown]
# ## Figure 5: ball-push

# %%
env_figures.env_figure("fig5", ctx)
