"""Row and column labels of the reports: rgsc's setting labels, the paper's headings for them,
and the names of the methods and of the ``Avg`` and ceiling rows."""

from __future__ import annotations

import pandas as pd

from rgsc.names import setting_label

CEILING = "ceiling"
#: The pendulum ceiling over random draws of start states (:mod:`rgsc.reporting.random_ceiling`):
#: the fraction of draws a controller meets, and of draws no controller is excluded from.
CEILING_MET = "ceiling_random_met"
CEILING_OPEN = "ceiling_random_open"
CEILING_ROWS = (CEILING, CEILING_MET, CEILING_OPEN)
AVG = "Avg"
METHOD_NAMES = {
    "oracle": "Oracle",
    "fixed": "Fixed",
    "joint": "Joint",
    "per": "PER",
    "td": "TD-error-guided",
    "rgsc": "RGSC (reward-guided)",
    "rgsc_eta1": "RGSC, η = 1 (as written)",
    "rgsc_k1": "RGSC, K = 1",
    CEILING: "Ceiling",
    CEILING_MET: "Ceiling, random starts: met",
    CEILING_OPEN: "Ceiling, random starts: not excluded",
}
#: Heading order of two-variable settings, as the paper writes them: (pole, cart).
DISPLAY_KEYS = {"rgsc/CartPoleContinuous-v0": ("pole_mass", "cart_mass")}
#: A comparison's test settings as heading columns, one per variable, in the paper's order
#: (Table 4: cart mass, then pole mass); the grids keep the paper's "(pole,cart)" labels.
METHOD_KEYS = {"rgsc/CartPoleContinuous-v0": ("cart_mass", "pole_mass")}


def parse_label(label: str) -> dict[str, float]:
    """``"cart_mass=1,pole_mass=0.1"`` -> ``{"cart_mass": 1.0, "pole_mass": 0.1}``."""
    out = {}
    for part in str(label).split(","):
        k, sep, v = part.partition("=")
        if not sep:
            raise ValueError(f"not a setting label: {label!r}")
        out[k] = float(v)
    return out


def pretty_label(label: str, env_id: str) -> str:
    """The paper's heading for one of our labels: ``4``, ``(0.1,1)``; other labels unchanged."""
    try:
        s = parse_label(label)
    except ValueError:
        return METHOD_NAMES.get(label, label)
    if len(s) == 1:
        return f"{next(iter(s.values())):g}"
    keys = DISPLAY_KEYS.get(env_id, tuple(sorted(s)))
    return "(" + ",".join(f"{s[k]:g}" for k in keys) + ")"


def key_heading(env_id: str, keys: list[str]) -> str:
    """``mass``, or ``(pole, cart)`` for cart-pole (the paper's order)."""
    keys = list(DISPLAY_KEYS.get(env_id, sorted(keys)))
    if len(keys) == 1:
        return keys[0]
    return "(" + ", ".join(k.removesuffix("_mass") for k in keys) + ")"


def heading_columns(labels: pd.Index, keys: tuple[str, ...]) -> pd.MultiIndex:
    """One heading column per variable (``test cart``, ``test pole``) from setting labels;
    other labels (``Avg``) go in the first column, the others left blank."""
    rows = []
    for label in labels:
        try:
            s = parse_label(label)
        except ValueError:
            rows.append((label, *[""] * (len(keys) - 1)))
            continue
        rows.append(tuple(f"{s[k]:g}" for k in keys))
    names = [f"test {k.removesuffix('_mass')}" for k in keys]
    return pd.MultiIndex.from_tuples(rows, names=names)


def setting_labels(settings: list[dict[str, float]]) -> list[str]:
    """rgsc's labels of ``settings``, in their order."""
    return [setting_label(s) for s in settings]
