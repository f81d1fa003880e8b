"""Learning agents: DDPG (Lillicrap et al., 2016, as in Emami's code) with uniform or
prioritized replay, and the deterministic :class:`Policy` objects they produce.

* :mod:`~rgsc.agents.config`: :class:`DDPGConfig`;
* :mod:`~rgsc.agents.networks`: :class:`Actor` and :class:`Critic`;
* :mod:`~rgsc.agents.optim`: ``FastAdam``, the optimiser;
* :mod:`~rgsc.agents.ddpg`: the agent, :class:`DDPG`, with its autograd update;
* :mod:`~rgsc.agents.native`: the same update in C++ (same bits, faster);
* :mod:`~rgsc.agents.replay`, :mod:`~rgsc.agents.noise`, :mod:`~rgsc.agents.policy`.

``load_policy(path)`` loads a saved policy folder with only the actor network; it does not
need the training code. Training one policy on one fixed setting is :func:`rgsc.training.train`.
"""

from rgsc.agents.config import DDPGConfig
from rgsc.agents.ddpg import DDPG, TrainResult
from rgsc.agents.networks import Actor, Critic
from rgsc.agents.noise import GaussianNoise, NoNoise, OrnsteinUhlenbeckNoise
from rgsc.agents.policy import Policy, has_policy, load_policy, save_policy
from rgsc.agents.replay import Batch, MinTree, PrioritizedReplayBuffer, ReplayBuffer, SumTree

__all__ = [
    "DDPG",
    "Actor",
    "Batch",
    "Critic",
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
    "has_policy",
    "load_policy",
    "save_policy",
]
