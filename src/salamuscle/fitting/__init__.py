"""Fitting the muscle parameters to target kinematics (thesis chapter 4): parameter spaces,
the objective, ask/tell optimisers (PSO, CMA-ES), the run store, the run loop, campaigns
and executors (local, Dask). docs/fitting.md explains each."""

from salamuscle.fitting.campaign import Campaign, load_campaign, run_campaign
from salamuscle.fitting.executors import DaskExecutor, LocalExecutor
from salamuscle.fitting.objective import Evaluation, Objective
from salamuscle.fitting.optimizers import CMAES, ParticleSwarm, make_optimizer, restore
from salamuscle.fitting.run import FitConfig, FitResult, export_parameters, run_fit
from salamuscle.fitting.spaces import ParameterSpace, load_space, space_from_toml, thesis_space
from salamuscle.fitting.store import RunStore

__all__ = [
    "CMAES",
    "Campaign",
    "DaskExecutor",
    "Evaluation",
    "FitConfig",
    "FitResult",
    "LocalExecutor",
    "Objective",
    "ParameterSpace",
    "ParticleSwarm",
    "RunStore",
    "export_parameters",
    "load_campaign",
    "load_space",
    "make_optimizer",
    "restore",
    "run_campaign",
    "run_fit",
    "space_from_toml",
    "thesis_space",
]
