"""The experiment layer: run specs, the paper's profiles, the run store and executors.

from rgsc.experiments import experiment_specs, run_sweep, RunStore
specs = experiment_specs("table1", "quick")
run_sweep(specs)                         # local pool; RGSC_EXECUTOR=ray for a cluster
"""

from rgsc.experiments.executors import SweepResult, run_sweep
from rgsc.experiments.plan import all_specs, budget_specs, experiment_specs, learner_check_specs
from rgsc.experiments.profiles import EXPERIMENTS, PROFILES, get_experiment, get_profile
from rgsc.experiments.spec import METHODS, CurriculumSpec, EvalSpec, RunSpec
from rgsc.experiments.store import RunStore

__all__ = [
    "EXPERIMENTS",
    "METHODS",
    "PROFILES",
    "CurriculumSpec",
    "EvalSpec",
    "RunSpec",
    "RunStore",
    "SweepResult",
    "all_specs",
    "budget_specs",
    "experiment_specs",
    "get_experiment",
    "get_profile",
    "learner_check_specs",
    "run_sweep",
]
