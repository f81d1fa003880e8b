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
# # Figures 1 and 6 — RGSC curricula on the pendulum
#
# > *Figure 1: Cherry-picked comparison of two separate curricula evolution during training,
# > represented as a heat-map to demonstrate probability distribution.* — *Figure 6:
# > Additional Sample Curricula for Pendulum training by Reward-guided Stochastic Curriculum.*
#
# One heatmap per RGSC run of Table 3 (the first runs, not cherry-picked): the probability the
# curriculum gave each training mass (rows) at each bandit step (columns). Then the mean
# curriculum over every RGSC run of Tables 3–5 (cart-pole: each variable's bandit).
#
# **Parameters** (papermill; `rgsc report --profile P` runs every notebook in order):
# `profile` (smoke, quick, paper), `runs_dir` (the run store), `results_dir`, `figures_dir`,
# and `train` (set it by hand to train missing runs first; finished runs are reused). Reports
# never train: `rgsc run` does, and `make reproduce` calls it before the notebooks. Opened as
# it is (JupyterLab's Run All), a notebook trains nothing: it shows the committed records,
# `paper`'s once all its runs are in, else `quick`'s. Every number below is read from the run
# store, written by the project's own training; the paper's numbers come from `data/paper/`.
#
# **Editing.** This notebook is kept as text too, in `notebooks/08_curricula_fig1_fig6.py`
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
from rgsc.reporting import ReportContext, claims, figures
from rgsc.experiments import experiment_specs

ctx = ReportContext.create(
    profile, runs_dir=runs_dir, results_dir=results_dir, figures_dir=figures_dir,
    experiments=['fig1', 'fig6', 'fig_eta1'],
)
ctx

# %% [markdown]
# ## Runs

# %%
if train:
    ctx.sweep(
        experiment_specs("fig1", ctx.profile)
        + experiment_specs("fig6", ctx.profile)
        + experiment_specs("fig_eta1", ctx.profile)
    )
ctx.status("fig1", "fig6", "fig_eta1", "table3", "table4", "table5")

# %% [markdown]
# ## Curriculum histories (tidy)

# %%
curricula = figures.curriculum_frame(["fig1", "fig6", "table3", "table4", "table5"], ctx)
curricula

# %% [markdown]
# ## Save
#
# Gzip-compressed, probabilities to 6 significant digits: cart-pole's curricula take thousands
# of bandit steps (one per episode). Each run's `curriculum.json` holds every digit.

# %%
ctx.save_table(curricula, "curricula", index=False, compressed=True, float_format="%.6g")

# %% [markdown]
# ## Figure 1

# %%
figures.curriculum_heatmaps("fig1", ctx)

# %% [markdown]
# ## Figure 6

# %%
figures.curriculum_heatmaps("fig6", ctx)

# %% [markdown]
# ## RGSC with η = 1, as eq. 2 is printed
#
# The first runs of Table 3's η = 1 column (rgsc's default η is a documented choice:
# `docs/decisions.md`).

# %%
figures.curriculum_heatmaps("fig_eta1", ctx)

# %% [markdown]
# ## Mean curricula over trials

# %%
figures.curriculum_means(ctx)

# %% [markdown]
# ## The paper's claims on the curricula
#
# Verdicts by the rules of `rgsc.reporting.claims` (`docs/decisions.md`, "Claims").

# %%
claims.style_claims(claims.claims_for("fig1", ctx))
