"""Watch a saved policy: one episode on any test setting, for any number of steps, as a GIF.

:func:`record` (:mod:`~rgsc.play.recording`) runs one deterministic episode of a policy (a
saved actor from :func:`rgsc.agents.load_policy`, or any ``obs -> action`` callable such as a
reference controller) from ``reset(seed)``, with the env's registered time limit lifted as
:mod:`rgsc.protocols` lifts it, and keeps the env's own frames (``render_mode="rgb_array"``)
together with the trajectory and, per state, the quantity the test protocol reads: the
deviation from upright for the pendulums, the pole's angle for cart-pole, the ball–goal
distance for ball-push. :func:`write_animation` (:mod:`~rgsc.play.animation`) writes the
frames as a GIF (Pillow) or an MP4 (when ``ffmpeg`` is on ``PATH``), atomically.

Runs are found by folder, by hash (:func:`resolve_run`) or by table, training setting and seed
(:func:`select_run`); :func:`list_runs` lists what can be played (:mod:`~rgsc.play.runs`).
``rgsc play`` (:func:`prepare`, :func:`play`, :func:`describe`: :mod:`~rgsc.play.job`) and
``rgsc runs`` are the command-line forms. The names are read from the package
(``from rgsc import play; play.record``).
"""

from rgsc.play.animation import FORMATS, check_out, gif_bytes, write_animation, write_bytes
from rgsc.play.job import Job, describe, play, prepare
from rgsc.play.recording import (
    DEFAULT_WIDTH,
    STEP_SECONDS,
    Policy,
    Recording,
    check_physics,
    measure,
    measure_of,
    record,
    window_max,
)
from rgsc.play.runs import (
    EXTRA_TABLES,
    list_runs,
    load_run,
    method_of,
    parse_setting,
    resolve_run,
    run_stores,
    select_run,
    table_specs,
    train_setting,
)

__all__ = [
    "DEFAULT_WIDTH",
    "EXTRA_TABLES",
    "FORMATS",
    "STEP_SECONDS",
    "Job",
    "Policy",
    "Recording",
    "check_out",
    "check_physics",
    "describe",
    "gif_bytes",
    "list_runs",
    "load_run",
    "measure",
    "measure_of",
    "method_of",
    "parse_setting",
    "play",
    "prepare",
    "record",
    "resolve_run",
    "run_stores",
    "select_run",
    "table_specs",
    "train_setting",
    "window_max",
    "write_animation",
    "write_bytes",
]
