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
# # Protocols — the pendulum tables re-scored under the declared variants, and cart-pole's dead runs
#
# Not in the paper. The printed pendulum protocol (300-step episodes from 6 shared starts)
# cannot be met by any controller at the heavy test masses, so every method scores 0 there.
# The saved actors of Tables 1, 6 and 3 are scored again, without training, under the variants
# declared in `rgsc.protocols` before any saved policy was scored (`docs/decisions.md`,
# "Protocol variants (declared before scoring)"): **printed** (the default, it must reproduce
# each run's own evaluation), **feasible_T** (episodes long enough for the reference
# controller at every mass: 600 steps on gym, 800 on pymunk), **independent_starts** (each
# trial its own 6 starts, many draws) and **per_episode**. Each table is shown with the
# ceiling (the reference controller) under the same protocol. The scores are kept in
# `protocol_scores.csv.gz` and reused by rebuilds; `protocol_cost.csv` is what the scoring
# cost.
#
# **Parameters** (papermill; `rgsc report --profile P` runs every notebook in order):
# `profile` (smoke, quick, paper), `runs_dir` (the run store), `results_dir`, `figures_dir`,
# and `train` (set it by hand to train missing runs first; finished runs are reused). Reports
# never train: `rgsc run` does, and `make reproduce` calls it before the notebooks. Opened as
# it is (JupyterLab's Run All), a notebook trains nothing: it shows the committed records,
# `paper`'s once all its runs are in, else `quick`'s. Every number below is read from the run
# store, written by the project's own training; the paper's numbers come from `data/paper/`.
#
# **Editing.** This notebook is kept as text too, in `notebooks/14_protocols.py` (jupytext's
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
from rgsc.reporting import ReportContext, protocol_tables

ctx = ReportContext.create(
    profile, runs_dir=runs_dir, results_dir=results_dir, figures_dir=figures_dir,
)
ctx

# %% [markdown]
# ## Re-score (or reuse the kept scores) and write every output

# %%
draws = protocol_tables.draws_for(ctx.profile)
out = protocol_tables.build(ctx, independent_draws=draws)
out['cost']

# %% [markdown]
# ## The printed protocol against each run's own evaluation

# %%
out['check']

# %% [markdown]
# ## Table 1 (gym), per protocol, with the ceiling row

# %%
out['table1']

# %% [markdown]
# ## Table 6 (pymunk), per protocol

# %%
out['table6']

# %% [markdown]
# ## Table 3 (gym methods), per protocol; the oracle in-sample and cross-fitted

# %%
out['table3']

# %% [markdown]
# ## independent_starts: the spread across draws beside the interval over trials

# %%
out['table1_draws']

# %%
out['table3_draws']

# %% [markdown]
# ## Table 3's methods compared (different / equivalent within ±Δ / inconclusive), on the test settings where the ceiling is above 0

# %%
out['comparisons']

# %% [markdown]
# ## The pendulum claims under each protocol

# %%
out['claims']

# %% [markdown]
# ## Success against the test-episode length T

# %%
out['curves'].pivot_table(index=['table', 'line'], columns='T', values='success')

# %% [markdown]
# ## Cart-pole: dead runs, and how the failed test episodes end (Tables 7 and 4)
#
# A run is *dead* by the rule declared in `rgsc.protocols` (its training episodes stay below
# 30 steps to the end and its actor is saturated on 90% of fixed states): read from the
# training curve and the actor, never from test success, the same rule for every method. Each
# finished run's final actor plays the printed protocol again (Table 7's 12 settings, the 6
# shared starts, 500 steps), and each failed episode is classified: the cart left the track,
# or the pole fell. The re-rolled success is checked against each run's own `eval.csv`.

# %%
from rgsc.reporting import dead_runs

cart = dead_runs.dead_runs(ctx)
cart.save()
match = cart.check()["match"]
print(
    f"{len(cart.runs)} runs with their actor ({cart.missing_actor} kept without one); the "
    f"re-rolled success equals eval.csv in {int(match.sum())} of {len(match)} cells"
)
cart.counts()

# %%
cart.failures()

# %% [markdown]
# Table 7 with every run (`all`) and without the dead ones, with each row's run count, then
# Table 4 the same way (its oracle is the best grid row of that version). The committed
# tables and the claims stay on every run; this is a reading beside them.

# %%
cart.grid()

# %%
cart.methods()
