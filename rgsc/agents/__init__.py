"""Learning agents: DDPG (Lillicrap et al., 2016, as in Emami's code) with uniform or
prioritized replay, and the deterministic :class:`Policy` objects they produce.

* :mod:`~rgsc.agents.config`: :class:`DDPGConfig`;
* :mod:`~rgsc.agents.networks`: :class:`Actor` and :class:`Critic`;
* :mod:`~rgsc.agents.optim`: ``FastAdam``, the optimiser;
* :mod:`~rgsc.agents.ddpg`: the agent, :class:`DDPG`, with its autograd update;
* :mod:`~rgsc.agents.native`: the same update in C++ (same bits, faster);
* :mod:`~rgsc.agents.replay` (its trees: :mod:`~rgsc.agents.trees`), :mod:`~rgsc.agents.noise`,
  :mod:`~rgsc.agents.policy`.

``load_policy(path)`` loads a saved policy folder with only the actor network; it does not
need the training code. Training one policy on one fixed setting is :func:`rgsc.training.train`.
"""

from importlib import import_module
from typing import TYPE_CHECKING, Any

from rgsc.agents.config import DDPGConfig

# The rest needs torch (about 1.5 s to import), which a run spec, the experiment tables and
# most report notebooks never use: each name is imported from its module on first use.
_LAZY = {
    "DDPG": "ddpg", "TrainResult": "ddpg",
    "Actor": "networks", "Critic": "networks",
    "GaussianNoise": "noise", "NoNoise": "noise", "OrnsteinUhlenbeckNoise": "noise",
    "Policy": "policy", "has_policy": "policy", "load_policy": "policy", "save_policy": "policy",
    "Batch": "replay", "PrioritizedReplayBuffer": "replay", "ReplayBuffer": "replay",
    "MinTree": "trees", "SumTree": "trees",
}  # fmt: skip

if TYPE_CHECKING:
    from rgsc.agents.ddpg import DDPG, TrainResult
    from rgsc.agents.networks import Actor, Critic
    from rgsc.agents.noise import GaussianNoise, NoNoise, OrnsteinUhlenbeckNoise
    from rgsc.agents.policy import Policy, has_policy, load_policy, save_policy
    from rgsc.agents.replay import Batch, PrioritizedReplayBuffer, ReplayBuffer
    from rgsc.agents.trees import MinTree, SumTree


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module 'rgsc.agents' has no attribute {name!r}")
    value = getattr(import_module(f"rgsc.agents.{_LAZY[name]}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)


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
