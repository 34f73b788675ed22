"""The paper's experiments (amosii.md §9; paper §IV) as plain functions of (settings, seed):
the CLI, the server's REST jobs and the compensation search all call these."""

from server.experiments.runner import CONDITIONS, EXPERIMENTS, ExperimentResult, conditions_for, run_experiment, summarize
from server.experiments.trial import TrialResult, TrialSettings, run_trial

__all__ = [
    "CONDITIONS",
    "EXPERIMENTS",
    "ExperimentResult",
    "TrialResult",
    "TrialSettings",
    "conditions_for",
    "run_experiment",
    "run_trial",
    "summarize",
]
