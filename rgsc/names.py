"""The names rgsc gives things, shared by training, the experiment layer and the reports."""

from __future__ import annotations

from collections.abc import Mapping

#: The training methods (``rgsc.curriculum``): a fixed setting, joint (uniform) sampling,
#: prioritized replay over joint sampling, and the TD-error- and reward-guided bandits.
METHODS = ("fixed", "joint", "per", "td", "rgsc")
#: The methods whose curriculum is a bandit fed by pre/post evaluations.
BANDIT_METHODS = ("td", "rgsc")


def setting_label(setting: Mapping[str, float]) -> str:
    """``"name=value,..."`` with the names sorted, e.g. ``"cart_mass=1,pole_mass=0.1"``."""
    return ",".join(f"{k}={v:g}" for k, v in sorted(setting.items()))
