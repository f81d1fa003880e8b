"""Learning agents: DDPG (Lillicrap et al., 2016, as in Emami's code) with uniform or
prioritized replay, and the deterministic :class:`Policy` objects they produce.

``load_policy(path)`` loads a saved policy folder with only the actor network; it does not
need the training code.
"""

from rgsc.agents.ddpg import DDPG, DDPGConfig, TrainResult, train
from rgsc.agents.noise import GaussianNoise, NoNoise, OrnsteinUhlenbeckNoise
from rgsc.agents.policy import Actor, Policy, load_policy, save_policy
from rgsc.agents.replay import Batch, MinTree, PrioritizedReplayBuffer, ReplayBuffer, SumTree

__all__ = [
    "DDPG",
    "Actor",
    "Batch",
    "DDPGConfig",
    "GaussianNoise",
    "MinTree",
    "NoNoise",
    "OrnsteinUhlenbeckNoise",
    "Policy",
    "PrioritizedReplayBuffer",
    "ReplayBuffer",
    "SumTree",
    "TrainResult",
    "load_policy",
    "save_policy",
    "train",
]
