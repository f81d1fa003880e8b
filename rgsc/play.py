"""Watch a saved policy: one episode on any test setting, for any number of steps, as a GIF.

:func:`record` runs one deterministic episode of a policy (a saved actor from
:func:`rgsc.agents.load_policy`, or any ``obs -> action`` callable such as a reference
controller) from ``reset(seed)``, with the env's registered time limit lifted as
:mod:`rgsc.protocols` lifts it, and keeps the env's own frames (``render_mode="rgb_array"``)
together with the trajectory and, per state, the quantity the test protocol reads: the
deviation from upright for the pendulums, the pole's angle for cart-pole, the ball–goal
distance for ball-push. :func:`write_animation` writes the frames as a GIF (Pillow) or an MP4
(when ``ffmpeg`` is on ``PATH``), atomically.

Runs are found by folder, by hash (:func:`resolve_run`) or by table, training setting and seed
(:func:`select_run`); :func:`list_runs` lists what can be played. ``rgsc play`` and
``rgsc runs`` are the command-line forms.
"""

from __future__ import annotations

import functools
import io
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rgsc.agents.policy import has_policy
from rgsc.envs import ENVS, physics_keys
from rgsc.evaluation import PENDULUM_ENVS, ball_distance, eval_seeds, pendulum_angle
from rgsc.files import atomic_write_bytes
from rgsc.paths import ROOT, committed_runs

Policy = Callable[[np.ndarray], np.ndarray]

#: Seconds of simulated time per env step: the default frame rate plays an episode in real time.
STEP_SECONDS = {
    "rgsc/Pendulum-v0": 0.05,
    "rgsc/PymunkPendulum-v0": 0.05,
    "rgsc/BallPush-v0": 0.05,
    "rgsc/CartPoleContinuous-v0": 0.02,
}
#: Frames are downscaled to this width (pixels) unless told otherwise: a 600-step pendulum
#: GIF stays about a megabyte.
DEFAULT_WIDTH = 320
FORMATS = (".gif", ".mp4")
#: What :func:`list_runs` and :func:`select_run` know as tables besides the paper's experiments.
EXTRA_TABLES = ("budgets", "learner_check")
_ENGINE = {env_id: engine for engine, env_id in PENDULUM_ENVS.items()}


def measure_of(env_id: str) -> tuple[str, str]:
    """(name, axis label) of the per-state quantity :func:`record` returns for ``env_id``."""
    if env_id in _ENGINE:
        return "deviation_deg", "deviation from upright (°)"
    if env_id == "rgsc/CartPoleContinuous-v0":
        return "pole_angle_deg", "pole angle from upright (°)"
    return "distance", "ball–goal distance"


def measure(env_id: str, obs: np.ndarray) -> np.ndarray:
    """The per-state quantity of :func:`measure_of` from observations ``(..., obs_dim)``."""
    if env_id in _ENGINE:
        return np.degrees(np.abs(pendulum_angle(obs, _ENGINE[env_id])))
    if env_id == "rgsc/CartPoleContinuous-v0":
        return np.degrees(np.abs(obs[..., 2]))
    return ball_distance(obs)


@dataclass
class Recording:
    """One recorded episode. States are indexed ``0..n``: 0 the start, ``t`` after step ``t``."""

    env_id: str
    physics: dict[str, float]
    seed: int
    steps: int
    """Steps asked for; the episode may end sooner when it terminates (cart-pole falls)."""
    obs: np.ndarray
    """``(n + 1, obs_dim)`` observations."""
    actions: np.ndarray
    """``(n, act_dim)`` the actions taken, clipped to the action space."""
    rewards: np.ndarray
    """``(n,)``."""
    terminated: bool
    frames: list[np.ndarray]
    """The kept frames, ``(H, W, 3)`` uint8, downscaled (empty when not rendered)."""
    frame_steps: np.ndarray
    """The state index of each kept frame: ``0, every, 2·every, …`` (and ``n`` when the
    episode terminated between two kept frames)."""
    every: int

    @property
    def n_steps(self) -> int:
        return len(self.rewards)

    @property
    def measure_name(self) -> str:
        return measure_of(self.env_id)[0]

    @property
    def values(self) -> np.ndarray:
        """``(n + 1,)`` the per-state quantity of :func:`measure_of`."""
        return measure(self.env_id, self.obs)

    @property
    def deviation_deg(self) -> np.ndarray | None:
        """``(n + 1,)`` |deviation from upright| in degrees per state (pendulums), else None."""
        return self.values if self.env_id in _ENGINE else None

    @property
    def fps(self) -> float:
        """Frames per second that play the episode in real time."""
        return 1.0 / (STEP_SECONDS[self.env_id] * self.every)

    @property
    def episode_return(self) -> float:
        return float(self.rewards.sum())


def check_physics(env_id: str, physics: Mapping[str, Any]) -> dict[str, float]:
    """``physics`` as floats; ``ValueError`` naming an unknown key or a non-positive value."""
    keys = physics_keys(env_id)
    out = {}
    for k, v in physics.items():
        if k not in keys:
            raise ValueError(f"unknown physics key {k!r} for {env_id} (known: {', '.join(keys)})")
        try:
            f = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"physics value {k}={v!r} is not a number") from None
        if not (f > 0 and np.isfinite(f)):
            raise ValueError(f"physics value {k}={v!r} must be a finite positive number")
        out[k] = f
    return out


@functools.lru_cache(maxsize=8)
def _font(size: int):
    from PIL import ImageFont

    return ImageFont.load_default(size=size)


def _label_frame(img, text: str):
    from PIL import ImageDraw

    draw = ImageDraw.Draw(img)
    font = _font(max(10, img.width // 26))
    box = draw.textbbox((0, 0), text, font=font)
    pad = 3
    draw.rectangle((0, img.height - box[3] - 2 * pad, box[2] + 2 * pad, img.height), fill="white")
    draw.text((pad, img.height - box[3] - pad), text, fill="black", font=font)
    return img


def _frame(env: Any, width: int, text: str | None) -> np.ndarray:  # (H, W, 3), downscaled, labelled
    from PIL import Image

    img = Image.fromarray(np.asarray(env.render(), dtype=np.uint8))
    if width and img.width > width:
        img = img.resize((width, round(img.height * width / img.width)), Image.Resampling.LANCZOS)
    if text:
        img = _label_frame(img, text)
    return np.asarray(img.convert("RGB"))


def record(
    policy: Policy,
    env_id: str,
    physics: Mapping[str, Any] | None = None,
    steps: int | None = None,
    seed: int | None = None,
    *,
    every: int = 1,
    width: int = DEFAULT_WIDTH,
    render: bool = True,
    label: bool = True,
) -> Recording:
    """Run ``policy`` for one episode of ``steps`` steps on ``env_id`` at ``physics``.

    ``steps`` defaults to the env's registered episode length and may be longer (the time
    limit is lifted); the episode stops early only when the env terminates. ``seed`` is the
    ``reset`` seed: by default the protocol's first test start (:func:`eval_seeds`). Every
    ``every``-th state's frame is kept (0, every, 2·every, …), downscaled to ``width`` pixels
    (0: full size) and, with ``label``, marked with the step and the protocol's quantity.
    The same arguments give the same frames and trajectory.
    """
    import gymnasium as gym

    import rgsc  # noqa: F401  (registers the envs)

    physics = check_physics(env_id, physics or {})
    steps = ENVS[env_id][1] if steps is None else int(steps)
    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps!r}")
    if int(every) < 1:
        raise ValueError(f"every must be >= 1, got {every!r}")
    every = int(every)
    seed = eval_seeds(1)[0] if seed is None else int(seed)
    env = gym.make(
        env_id, render_mode="rgb_array" if render else None, max_episode_steps=steps, **physics
    )
    if width and getattr(env.unwrapped, "screen_dim", 0) > width:
        env.unwrapped.screen_dim = width  # a renderer that can draw small: no downscaling
    name, _ = measure_of(env_id)
    unit = "°" if name.endswith("_deg") else ""
    what = {"deviation_deg": "from upright", "pole_angle_deg": "pole", "distance": "to goal"}[name]

    def text(t: int, o: np.ndarray) -> str | None:
        if not label:
            return None
        return f"step {t}/{steps}  {float(measure(env_id, o)):.1f}{unit} {what}"

    try:
        o, _ = env.reset(seed=seed)
        low, high = env.action_space.low, env.action_space.high
        obs, acts, rews = [np.asarray(o, dtype=np.float32)], [], []
        frames, frame_steps = [], []
        if render:
            frames.append(_frame(env, width, text(0, obs[0])))
            frame_steps.append(0)
        terminated = False
        for t in range(1, steps + 1):
            a = np.asarray(policy(obs[-1][None]), dtype=np.float32).reshape(low.shape)
            a = np.clip(a, low, high)
            o, r, terminated, truncated, _ = env.step(a)
            obs.append(np.asarray(o, dtype=np.float32))
            acts.append(a)
            rews.append(float(r))
            if render and (t % every == 0 or terminated):
                frames.append(_frame(env, width, text(t, obs[-1])))
                frame_steps.append(t)
            if terminated or truncated:
                break
    finally:
        env.close()
    act_dim = int(np.prod(env.action_space.shape))
    return Recording(
        env_id=env_id,
        physics=physics,
        seed=seed,
        steps=steps,
        obs=np.stack(obs),
        actions=np.asarray(acts, dtype=np.float32).reshape(-1, act_dim),
        rewards=np.asarray(rews, dtype=np.float64),
        terminated=bool(terminated),
        frames=frames,
        frame_steps=np.asarray(frame_steps, dtype=int),
        every=every,
    )


# --------------------------------------------------------------------------- writing frames
def check_out(path: str | os.PathLike) -> Path:
    """An output name: ``.gif``, or ``.mp4`` when ``ffmpeg`` is on ``PATH``; a folder that
    is not a file. ``ValueError`` naming the problem otherwise (before any work)."""
    p = Path(path)
    ext = p.suffix.lower()
    if ext not in FORMATS:
        raise ValueError(f"--out {str(p)!r}: the name must end in .gif or .mp4")
    if ext == ".mp4" and shutil.which("ffmpeg") is None:
        raise ValueError(
            f"--out {str(p)!r}: writing MP4 needs ffmpeg on PATH (not found); use .gif"
        )
    if p.is_dir():
        raise ValueError(f"--out {str(p)!r} is a folder")
    if p.parent.exists() and not p.parent.is_dir():
        raise ValueError(f"--out {str(p)!r}: {str(p.parent)!r} is a file, not a folder")
    return p


def gif_bytes(frames: Sequence[np.ndarray], fps: float) -> bytes:
    """The frames as a looping GIF at ``fps`` frames per second (Pillow; deterministic)."""
    from PIL import Image

    if not frames:
        raise ValueError("no frames to write")
    # One palette for every frame, from a few frames spread over the episode: quick, and no
    # flicker between frames (no dithering, so flat colours stay flat and compress well).
    sample = [frames[i] for i in np.linspace(0, len(frames) - 1, min(8, len(frames))).astype(int)]
    palette = Image.fromarray(np.concatenate(sample, axis=0)).quantize(
        colors=64, method=Image.Quantize.MEDIANCUT
    )
    images = [
        Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE) for f in frames
    ]
    buf = io.BytesIO()
    duration = max(20, round(1000.0 / float(fps)))  # ms; browsers slow delays under 20 ms
    images[0].save(
        buf, format="GIF", save_all=True, append_images=images[1:], duration=duration, loop=0
    )
    return buf.getvalue()


def _mp4_bytes(frames: Sequence[np.ndarray], fps: float) -> bytes:
    ffmpeg = shutil.which("ffmpeg")
    if ffmpeg is None:
        raise RuntimeError("writing MP4 needs ffmpeg on PATH")
    h, w = frames[0].shape[:2]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out.mp4"
        cmd = [ffmpeg, "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24",
               "-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "-",
               "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-pix_fmt", "yuv420p",
               "-vcodec", "libx264", "-bitexact", str(out)]  # fmt: skip
        data = b"".join(np.ascontiguousarray(f, dtype=np.uint8).tobytes() for f in frames)
        subprocess.run(cmd, input=data, check=True, capture_output=True)
        return out.read_bytes()


def write_animation(frames: Sequence[np.ndarray], path: str | os.PathLike, fps: float) -> Path:
    """Write ``frames`` to ``path`` (GIF, or MP4 by its name) atomically; returns the path."""
    p = check_out(path)
    data = _mp4_bytes(frames, fps) if p.suffix.lower() == ".mp4" else gif_bytes(frames, fps)
    return write_bytes(p, data)


def write_bytes(path: Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically, readable as any new file is (the umask's mode)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, data)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)
    return path


# --------------------------------------------------------------------------- finding runs
def run_stores() -> list[Path]:
    """Where hashes are looked up: ``$RGSC_RUNS`` if set, else the committed ``paper`` and
    ``quick`` records and the local store ``runs/``."""
    if os.environ.get("RGSC_RUNS"):
        return [Path(os.environ["RGSC_RUNS"]).expanduser()]
    return [committed_runs("paper"), committed_runs("quick"), ROOT / "runs"]


def resolve_run(text: str) -> Path:
    """A run folder (a path), or a run's hash or its unique prefix (6+ characters) in
    :func:`run_stores`. ``ValueError`` naming ``text`` when there is none or several."""
    p = Path(text).expanduser()
    if p.is_dir():
        return p
    name = str(text)
    if len(name) >= 6 and all(c in "0123456789abcdef" for c in name):
        hits = sorted(
            {d.resolve() for root in run_stores() if root.is_dir() for d in root.glob(name + "*")
             if d.is_dir() and (d / "spec.json").is_file()}
        )  # fmt: skip
        if len(hits) == 1:
            return hits[0]
        if len(hits) > 1:
            raise ValueError(f"run {name!r} is ambiguous: {len(hits)} runs start with it")
    where = ", ".join(str(r) for r in run_stores())
    raise ValueError(f"unknown run {name!r}: not a folder, nor a run hash in {where}")


def table_specs(table: str, profile: str) -> list:
    """The runs of ``table`` (an experiment, ``budgets`` or ``learner_check``) in ``profile``."""
    from rgsc.experiments import profiles

    if table == "budgets":
        return profiles.budget_specs(profile)
    if table == "learner_check":
        return profiles.learner_check_specs(profile)
    if table not in profiles.EXPERIMENTS:
        known = ", ".join([*profiles.EXPERIMENTS, *EXTRA_TABLES])
        raise ValueError(f"unknown table {table!r} (known: {known})")
    return profiles.experiment_specs(table, profile)


def method_of(spec: Any, table: str) -> str:
    """A run's column: a learner-check arm, a variant name (``rgsc_eta1``) or its method."""
    from rgsc.experiments.profiles import column_of, learner_arm_of

    if table == "learner_check":
        return learner_arm_of(spec) or spec.method
    return column_of(spec)


def train_setting(spec: Any) -> str:
    """``mass=10``, ``cart_mass=1,pole_mass=0.1`` for a fixed run; a curriculum's settings."""
    return ",".join(f"{k}={'/'.join(f'{v:g}' for v in vs)}" for k, vs in spec.variables)


def parse_setting(text: str | Sequence[str]) -> dict[str, float]:
    """``"mass=10"`` or ``"cart_mass=1,pole_mass=0.1"`` (or a list of such) as a dict;
    ``ValueError`` naming a malformed item."""
    items = [text] if isinstance(text, str) else list(text)
    out: dict[str, float] = {}
    for item in (i.strip() for chunk in items for i in chunk.split(",")):
        if not item:
            continue
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise ValueError(f"expected NAME=VALUE, got {item!r}")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ValueError(f"value of {name!r} is not a number: {value!r}") from None
    return out


def list_runs(profile: str = "paper", table: str | None = None, store: Path | None = None):
    """One row per run of ``profile`` (of ``table``, or of every table): hash, the tables it
    belongs to, env, method, training setting, seed, and whether it is finished and has a saved
    policy in ``store`` (default :func:`rgsc.paths.report_store`)."""
    import pandas as pd

    from rgsc.experiments.profiles import EXPERIMENTS, get_profile
    from rgsc.paths import report_store

    get_profile(profile)
    root = Path(store) if store is not None else report_store(profile)
    names = [table] if table else [*EXPERIMENTS, *EXTRA_TABLES]
    rows: dict[str, dict[str, Any]] = {}
    for name in names:
        for s in table_specs(name, profile):
            row = rows.get(s.hash)
            if row is not None:
                row["tables"] += f",{name}"
                continue
            run = root / s.hash
            rows[s.hash] = {
                "hash": s.hash,
                "tables": name,
                "env": s.env_id.removeprefix("rgsc/"),
                "method": method_of(s, name),
                "train": train_setting(s),
                "seed": s.seed,
                "done": (run / "DONE").is_file(),
                "policy": has_policy(run),
            }
    cols = ["hash", "tables", "env", "method", "train", "seed", "done", "policy"]
    return pd.DataFrame(list(rows.values()), columns=cols)


def select_run(
    table: str,
    *,
    profile: str = "paper",
    train: Mapping[str, float] | None = None,
    method: str | None = None,
    seed: int = 0,
    store: Path | None = None,
) -> Path:
    """The run folder of ``table``'s run with this training setting (grids), method (method
    tables) and seed, in ``store`` (default the profile's :func:`rgsc.paths.report_store`).
    ``ValueError`` naming the bad choice when there is no such run (nothing is trained)."""
    from rgsc.experiments.profiles import get_profile
    from rgsc.paths import report_store

    get_profile(profile)
    specs = table_specs(table, profile)
    methods = sorted({method_of(s, table) for s in specs})
    method = method or ("fixed" if "fixed" in methods else None)
    if method not in methods:
        raise ValueError(f"unknown method {method!r} for {table} (known: {', '.join(methods)})")
    specs = [s for s in specs if method_of(s, table) == method]
    if train:
        env_id = specs[0].env_id
        want = check_physics(env_id, train)
        settings = sorted({train_setting(s) for s in specs})
        specs = [s for s in specs if {k: v[0] for k, v in s.variables if len(v) == 1} == want]
        if not specs:
            shown = ",".join(f"{k}={v:g}" for k, v in want.items())
            raise ValueError(f"no {table} run trained on {shown!r} (known: {'; '.join(settings)})")
    elif method == "fixed" and len({train_setting(s) for s in specs}) > 1:
        raise ValueError(f"{table}: say which training setting (--train NAME=VALUE)")
    seeds = sorted({s.seed for s in specs})
    specs = [s for s in specs if s.seed == seed]
    if not specs:
        raise ValueError(f"no {table} {method} run with seed {seed!r} (known: {seeds})")
    root = Path(store) if store is not None else report_store(profile)
    run = root / specs[0].hash
    if not (run / "DONE").is_file():
        raise ValueError(f"run {specs[0].hash} ({table}, seed {seed}) is not finished in {root}")
    return run


def load_run(run: Path):
    """(policy, spec dict) of a run folder; ``ValueError`` when it has no saved policy."""
    import json

    from rgsc.agents import load_policy

    if not has_policy(run):
        raise ValueError(f"run {run.name!r} has no saved policy (in {run})")
    spec_path = run / "spec.json"
    spec = json.loads(spec_path.read_text()) if spec_path.is_file() else {}
    policy = load_policy(run)
    spec.setdefault("env_id", policy.metadata.get("env_id"))
    if spec.get("env_id") not in ENVS:
        raise ValueError(f"run {run.name!r}: unknown env {spec.get('env_id')!r}")
    return policy, spec


# --------------------------------------------------------------------------- rgsc play
@dataclass
class Job:
    """A checked ``rgsc play``: everything is valid once it exists; :func:`play` does the work."""

    run: Path
    policy: Policy
    spec: dict[str, Any]
    env_id: str
    physics: dict[str, float]
    steps: int
    seed: int
    every: int
    width: int
    fps: float | None
    out: Path


def prepare(
    run: str | None = None,
    *,
    out: str | os.PathLike,
    table: str | None = None,
    profile: str = "paper",
    train: Mapping[str, float] | None = None,
    method: str | None = None,
    seed: int | None = None,
    physics: Mapping[str, float] | None = None,
    steps: int | None = None,
    episode: int = 0,
    every: int = 1,
    width: int = DEFAULT_WIDTH,
    fps: float | None = None,
) -> Job:
    """Check every choice of ``rgsc play`` before any work: ``ValueError`` naming the bad one.

    The run is ``run`` (a folder or a hash) or ``table``'s run with ``train``, ``method`` and
    ``seed`` (the training seed, default 0) in ``profile``. The test physics default to the
    run's training setting (a fixed run's), else the env's defaults; the episode starts from
    the protocol's test start ``episode`` (``reset(seed=EVAL_SEED + episode)``).
    """
    target = check_out(out)
    if run is not None and table is not None:
        raise ValueError(f"give a run ({run!r}) or --table ({table!r}), not both")
    if run is None and table is None:
        raise ValueError("say which run: a run folder or hash, or --table with --train/--seed")
    if run is not None:
        for name, value in (("--train", train), ("--method", method), ("--seed", seed)):
            if value:
                raise ValueError(f"{name} {value!r} picks a run with --table; the test start is "
                                 "--episode")  # fmt: skip
        folder = resolve_run(run)
    else:
        folder = select_run(table, profile=profile, train=train, method=method, seed=seed or 0)  # type: ignore[arg-type]
    for name, value in (("--steps", steps), ("--every", every), ("--fps", fps)):
        if value is not None and not value > 0:
            raise ValueError(f"{name} must be positive, got {value!r}")
    if not int(episode) >= 0:
        raise ValueError(f"--episode must be >= 0, got {episode!r}")
    if not int(width) >= 0:
        raise ValueError(f"--width must be >= 0, got {width!r}")
    policy, spec = load_run(folder)
    env_id = spec["env_id"]
    if physics:
        test = check_physics(env_id, physics)
    else:
        variables = spec.get("variables", {})
        single = {k: float(v[0]) for k, v in variables.items() if len(v) == 1}
        test = single if len(single) == len(variables) else {}
    steps = ENVS[env_id][1] if steps is None else int(steps)
    start = eval_seeds(int(episode) + 1)[int(episode)]
    return Job(folder, policy, spec, env_id, test, steps, start, int(every), int(width), fps,
               target)  # fmt: skip


def play(job: Job) -> tuple[Path, Recording]:
    """Record ``job``'s episode and write its animation; returns (path, recording)."""
    rec = record(job.policy, job.env_id, job.physics, job.steps, job.seed, every=job.every,
                 width=job.width)  # fmt: skip
    fps = job.fps if job.fps is not None else rec.fps
    return write_animation(rec.frames, job.out, fps), rec


def window_max(values: np.ndarray, T: int, window: int | None = None) -> float:
    """The max of ``values`` (per state, 0 the start) over the protocol's window of an episode
    of ``T`` steps: its last :data:`rgsc.evaluation.WINDOW` states, ``T - window + 1 .. T``."""
    from rgsc.evaluation import WINDOW

    w = WINDOW if window is None else int(window)
    if not 1 <= w <= T < len(values):
        raise ValueError(f"need 1 <= window ({w}) <= T ({T}) < {len(values)} states")
    return float(np.max(values[T - w + 1 : T + 1]))


def describe(job: Job, rec: Recording) -> str:
    """One line on what was played, for ``rgsc play``."""
    from rgsc.evaluation import THRESHOLD_DEG, WINDOW

    spec = job.spec
    trained = ",".join(
        f"{k}={'/'.join(f'{v:g}' for v in vs)}" for k, vs in spec.get("variables", {}).items()
    )
    test = ",".join(f"{k}={v:g}" for k, v in rec.physics.items()) or "defaults"
    line = (f"run {job.run.name} ({spec.get('method', '?')} on {trained}, seed "
            f"{spec.get('seed', '?')}) on {job.env_id} {test}: {rec.n_steps} steps from start "
            f"seed {rec.seed}")  # fmt: skip
    if rec.terminated:
        line += " (terminated)"
    dev = rec.deviation_deg
    if dev is not None and rec.n_steps >= WINDOW:
        m = window_max(dev, rec.n_steps)
        verdict = "below" if m < THRESHOLD_DEG else "not below"
        line += (f"; max deviation over the last {WINDOW} steps {m:.1f}° ({verdict} the "
                 f"protocol's {THRESHOLD_DEG:g}°)")  # fmt: skip
    return line
