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
# # Learner check — rgsc's cart-pole DDPG against SB3's DDPG and Gaussian noise
#
# Not in the paper. About a fifth of the cart-pole runs of Tables 4 and 7 never learn: their
# actor pushes one way on every state, and their training episodes stay 10–19 steps long. Is
# that DDPG on this task, or rgsc's DDPG? Three arms on two training settings, (pole 0.1, cart
# 5), where most runs die, and (pole 1, cart 1), the one the grid rates best; six seeds each
# at the paper profile's 320,000 env steps:
#
# * **rgsc_ou**: rgsc's DDPG as in the paper profile, Ornstein-Uhlenbeck noise: Table 7's own
#   runs (the same records, not retrained);
# * **sb3_ou**: Stable-Baselines3's DDPG with the same networks, learning rates, batch, γ, τ,
#   buffer, learning start and OU noise (what SB3 cannot express: `rgsc.integrations.sb3_ddpg`
#   and `docs/decisions.md`, "Learner check");
# * **rgsc_gaussian**: rgsc's DDPG with Gaussian noise (σ = 0.2, independent at every step),
#   all else as in rgsc_ou.
#
# Per run: **dead** by the rule declared in `rgsc.protocols` (the training curve's last tenth
# has a median episode below 30 steps *and* the actor is saturated on 90% of fixed states),
# never by test success; test **success** on Table 7's 12 test settings; how the final actor's
# test episodes **end** (track or pole); and **late_pass**, the fraction of second-half
# checkpoints that pass the run's own training setting.
# `rgsc run learner_check --profile paper` trains the missing runs (about 20 min each for
# rgsc, about an hour for SB3, per worker).
#
# **Parameters** (papermill; `rgsc report --profile P` runs every notebook in order):
# `profile` (smoke, quick, paper), `runs_dir` (the run store), `results_dir`, `figures_dir`,
# and `train` (set it by hand to train missing runs first; finished runs are reused). Reports
# never train: `rgsc run` does, and `make reproduce` calls it before the notebooks. Opened as
# it is (JupyterLab's Run All), a notebook trains nothing: it shows the committed records,
# `paper`'s once all its runs are in, else `quick`'s. Every number below is read from the run
# store, written by the project's own training; the paper's numbers come from `data/paper/`.
#
# **Editing.** This notebook is kept as text too, in `notebooks/13_learner_check.py`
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
from rgsc.reporting import ReportContext, learner_check
from rgsc.experiments import learner_check_specs

ctx = ReportContext.create(
    profile, runs_dir=runs_dir, results_dir=results_dir, figures_dir=figures_dir,
)
ctx

# %% [markdown]
# ## Runs
#
# With `train` set by hand, the sweep trains what is missing first.

# %%
if train:
    ctx.sweep(learner_check_specs(ctx.profile))
check = learner_check.learner_check(ctx)
print(f"{check.done} of {check.total} runs finished")

# %% [markdown]
# ## Per arm and training setting
#
# Success is the mean over seeds of each run's success rate on the 12 test settings, with a
# bootstrap 95% interval; `survived`, `ends_track`, `ends_pole` split the final actors' test
# episodes.

# %%
check.summary()

# %% [markdown]
# ## The declared reading
#
# Fixed in `docs/decisions.md` ("Learner check"): per training setting, once both arms have
# all six seeds, one-sided Fisher exact tests on the dead counts at α = 0.05
# (`p_base_more`: rgsc_ou dies more often than the other arm). Against the peer, "only rgsc's
# DDPG dies" needs rgsc_ou to die more often on some setting and the peer on none; "DDPG
# dies on this task" needs the peer to die at least as often on every setting. Gaussian
# noise "removes the dead runs" when none of its runs is dead.

# %%
print(learner_check.verdicts(check.reading()))
check.reading()

# %% [markdown]
# ## Per run

# %%
check.runs

# %% [markdown]
# ## Live runs whose final actor fails its own setting
#
# Tables 4 and 7 score each run's final actor. A live run whose final actor fails its own
# training setting may have passed it at most of its second-half checkpoints (`late_pass`):
# its success still flips late in training.

# %%
_, fails = learner_check.final_fails(check.runs)
fails[["arm", "train", "seed", "own_success", "late_pass", "ends_track", "ends_pole"]]

# %% [markdown]
# ## Save (CSV under the results folder)

# %%
check.save()

# %% [markdown]
# ## Figure (PNG and SVG under the figures folder)

# %%
check.figure()
