"""Writing an episode's frames: a GIF (Pillow) or an MP4 (when ``ffmpeg`` is on ``PATH``),
atomically (:func:`write_animation`)."""

from __future__ import annotations

import io
import os
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rgsc.files import atomic_write_bytes

FORMATS = (".gif", ".mp4")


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
