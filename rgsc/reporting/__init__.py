"""Reports: the paper's tables and figures regenerated from the run store, beside the paper's.

* :mod:`rgsc.reporting.paper` — the paper's Tables 1–7 (``data/paper``).
* :mod:`rgsc.reporting.tables` — our tables, the paper's and the difference, shaded like it
  (labels: :mod:`~rgsc.reporting.labels`; shading: :mod:`~rgsc.reporting.table_style`; the
  ceiling rows: :mod:`~rgsc.reporting.ceilings`).
* :mod:`rgsc.reporting.figures` — saving figures with their footer; the figures are in
  :mod:`~rgsc.reporting.curriculum_figures` (curriculum heatmaps),
  :mod:`~rgsc.reporting.curve_figures` (learning curves),
  :mod:`~rgsc.reporting.table_figures` (tables as heatmaps),
  :mod:`~rgsc.reporting.compute_figures` and :mod:`~rgsc.reporting.ablation_figures`.
* :mod:`rgsc.reporting.env_figures` — Figures 2–5: the environments, from their renderers.
* :mod:`rgsc.reporting.random_ceiling` — the pendulum ceiling under random start states.
* :mod:`rgsc.reporting.budgets` — the budget study: test curves against env steps, plateaus,
  and the measured cost of a profile; its figures in :mod:`rgsc.reporting.budget_figures`.
* :mod:`rgsc.reporting.claims` — the paper's claims, each with a verdict and an interval.
* :mod:`rgsc.reporting.ablation` — the K ablation (not in the paper): K = 1 against the
  profile's K on the pendulum, at the same training budget.
* :mod:`rgsc.reporting.learner_check` — the learner check (not in the paper): rgsc's
  cart-pole DDPG against Stable-Baselines3's and against Gaussian noise, with dead runs.
* :mod:`rgsc.reporting.pipeline` — runs the notebooks in ``notebooks/`` (papermill), several
  at once, each after those whose outputs it reads (:mod:`~rgsc.reporting.schedule`), and
  turns them into HTML reports (``rgsc report --profile P``; the pages:
  :mod:`~rgsc.reporting.notebook_html`; their folders: :mod:`~rgsc.reporting.report_files`),
  then writes their landing page (:mod:`~rgsc.reporting.index_page`).

The notebooks start from :class:`ReportContext` (profile, run store, output folders, and the
profile + machine label every output carries).
"""

import warnings

# tqdm.auto (the sweep's progress bar) warns in kernels without ipywidgets; reports pass
# progress=False, so the warning is noise in every notebook.
warnings.filterwarnings("ignore", message="IProgress not found")

from rgsc.machine import machine_info, machine_label  # noqa: E402
from rgsc.reporting.context import ReportContext  # noqa: E402

__all__ = ["ReportContext", "machine_info", "machine_label"]
