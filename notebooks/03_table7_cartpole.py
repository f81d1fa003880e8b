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
# # Table 7 — cart-pole, (pole, cart) train × test
#
# > *Table 7: Cart-pole success rate for policies trained on individual environment settings
# > (higher is better). Note that the column and row headings contain the trained/tested pole
# > and cart masses respectively within brackets*
#
# Our train setting × test setting grid, each row's average, and a `ceiling` row, beside the
# paper's Table 7 and the difference (ours − paper), shaded like the paper (darker is worse).
# The ceiling is the reference controller of `rgsc.controllers` on the same test protocol,
# when that module is available.
#
# **Parameters** (papermill; `rgsc report --profile P` runs every notebook in order):
# `profile` (smoke, quick, paper), `runs_dir` (the run store), `results_dir`, `figures_dir`,
# and `train` (set it by hand to train missing runs first; finished runs are reused). Reports
# never train: `rgsc run` does, and `make reproduce` calls it before the notebooks. Opened as
# it is (JupyterLab's Run All), a notebook trains nothing: it shows the committed records,
# `paper`'s once all its runs are in, else `quick`'s. Every number below is read from the run
# store, written by the project's own training; the paper's numbers come from `data/paper/`.
#
# **Editing.** This notebook is kept as text too, in `notebooks/03_table7_cartpole.py`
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
    experiments=['table7'],
)
ctx

# %% [markdown]
# ## Runs
#
# Finished of total. `rgsc run` trains the missing ones (with `train` set by hand, this
# notebook does first).

# %%
if train:
    ctx.sweep(experiment_specs("table7", ctx.profile))
ctx.status("table7")

# %% [markdown]
# ## Table 7: ours beside the paper's
#
# Below the tables: a bootstrap 95% interval over trials of each row's (or method's) average
# over test settings.

# %%
report = tables.grid_report("table7", ctx)
report

# %% [markdown]
# ## The paper's claims on this table
#
# Verdicts by the rules of `rgsc.reporting.claims` (`docs/decisions.md`, "Claims"); `paper` is
# the same statistic on the paper's own table. The summary notebook has every claim.

# %%
claims.style_claims(claims.claims_for("table7", ctx))

# %% [markdown]
# ## Save (CSV under the results folder)

# %%
report.save()

# %% [markdown]
# ## Figures (PNG and SVG under the figures folder)

# %%
figures.table_figure(report)

# %%
figures.learning_curves("table7", ctx)

# %%
figures.checkpoint_curves("table7", ctx)
