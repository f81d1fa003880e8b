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
# # Summary — the paper's claims against our runs
#
# Each claim of Sections 2 and 5 with a verdict and a 95% bootstrap interval over trials (see
# `rgsc.reporting.claims` for the statistics and the verdict rule); the same claims on the
# paper's own tables, which its data should pass; the compute cost of RGSC against the
# oracle's grid of ∏N policies from each run's `timings.json` and `curriculum.json`; a physics
# check listing every cell where the paper reports better than our reference controllers (not
# a claim of the paper); and how far each of our tables is from the paper's.
#
# **Parameters** (papermill; `rgsc report --profile P` runs every notebook in order):
# `profile` (smoke, quick, paper), `runs_dir` (the run store), `results_dir`, `figures_dir`,
# and `train` (set it by hand to train missing runs first; finished runs are reused). Reports
# never train: `rgsc run` does, and `make reproduce` calls it before the notebooks. Opened as
# it is (JupyterLab's Run All), a notebook trains nothing: it shows the committed records,
# `paper`'s once all its runs are in, else `quick`'s. Every number below is read from the run
# store, written by the project's own training; the paper's numbers come from `data/paper/`.
#
# **Editing.** This notebook is kept as text too, in `notebooks/09_summary.py` (jupytext's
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
from rgsc.reporting import ReportContext, claims, figures, results_page, tables
from rgsc.experiments import all_specs

ctx = ReportContext.create(
    profile, runs_dir=runs_dir, results_dir=results_dir, figures_dir=figures_dir,
    experiments=[],
)
ctx
from rgsc.experiments.results import status_table

# %% [markdown]
# ## Runs

# %%
if train:
    ctx.sweep(all_specs(ctx.profile))
status = status_table(ctx.profile, ctx.store)
status

# %% [markdown]
# ## Compute: RGSC against the oracle's grid

# %%
compute = claims.compute_cost(ctx)
compute

# %% [markdown]
# ## Physics check: paper cells better than our reference controllers
#
# Not a claim of the paper: where its printed numbers beat a controller that knows the true
# physics, on the same protocol.

# %%
ceiling = claims.ceiling_check(ctx)
ceiling

# %% [markdown]
# ## Claims

# %%
verdicts = claims.check_claims(ctx, compute=compute)
claims.style_claims(verdicts)

# %% [markdown]
# ## The claims on the paper's own tables
#
# The paper's tables as trials at its trial counts (`rgsc.reporting.paper_trials`); every
# claim it makes should come out supported under the default reading. The `verdict …` columns
# read the trials otherwise.

# %%
selftest = claims.paper_self_test()
claims.style_claims(selftest)

# %% [markdown]
# ## Our tables against the paper's

# %%
overview = tables.overview(ctx)
overview

# %% [markdown]
# ## Save

# %%
ctx.save_table(status, "status", index=False)
ctx.save_table(compute, "compute")
ctx.save_table(ceiling, "ceiling_check", index=False)
ctx.save_table(overview, "overview")
ctx.save_table(verdicts, "claims")
ctx.save_table(selftest, "claims_selftest")

# %% [markdown]
# ## Figure

# %%
figures.compute_figure(compute, ctx)

# %% [markdown]
# ## RESULTS.md
#
# The page a reader meets first: every table beside the paper's, the claims, the heatmaps and
# the compute (`rgsc.reporting.results_page`).

# %%
results_page.write_results(ctx, verdicts, compute, ceiling)
