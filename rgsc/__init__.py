"""rgsc: the Reward-guided Stochastic Curriculum, reproduced.

``import rgsc`` registers the environments with Gymnasium (``rgsc/Pendulum-v0``,
``rgsc/CartPoleContinuous-v0``, ``rgsc/PymunkPendulum-v0``, ``rgsc/BallPush-v0``).
"""

from rgsc import envs as envs  # noqa: F401  (registers the envs)

__version__ = "0.1.0"
