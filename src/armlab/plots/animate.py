"""An animated GIF of the arm: the counterpart of the thesis's Simscape visualisation.

:func:`animate` draws, frame by frame, the two links of the simulated arm, the tip path
the reference asks for (forward kinematics of ``q_ref``), the path the tip has travelled
so far, and a faint "ghost" arm at the reference angles.  Pillow only (no matplotlib): a
fixed palette keeps the file small and every frame the same colours.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from armlab.errors import ParameterError

if TYPE_CHECKING:  # pragma: no cover
    from armlab.sim.result import SimulationResult

__all__ = ["animate", "check_options", "frame_times", "tip_path"]

# palette index: RGB
_PALETTE = [
    (255, 255, 255),  # 0 background
    (225, 225, 225),  # 1 workspace / ground
    (150, 150, 150),  # 2 reference tip path
    (31, 119, 180),   # 3 link 1
    (255, 127, 14),   # 4 link 2
    (30, 30, 30),     # 5 joints, text
    (44, 160, 44),    # 6 tip trace
    (214, 39, 40),    # 7 reference tip now
    (200, 200, 230),  # 8 ghost arm at the reference
]  # fmt: skip


def tip_path(q: np.ndarray, l1: float, l2: float) -> tuple[np.ndarray, np.ndarray]:
    """Elbow and tip positions (m), each of shape ``(n, 2)``, for angles ``q`` (n, 2) in rad."""
    q = np.asarray(q, dtype=float)
    q1 = q[:, 0]
    q12 = q1 + q[:, 1]
    elbow = np.stack([l1 * np.cos(q1), l1 * np.sin(q1)], axis=-1)
    tip = elbow + np.stack([l2 * np.cos(q12), l2 * np.sin(q12)], axis=-1)
    return elbow, tip


def frame_times(t_end: float, fps: float, speed: float = 1.0) -> np.ndarray:
    """Simulated times (s) of the frames: ``fps`` frames per second of playback, where one
    second of playback shows ``speed`` seconds of simulation."""
    n = max(int(np.floor(t_end / speed * fps + 1e-9)) + 1, 2)
    return np.linspace(0.0, t_end, n)


def check_options(*, fps: float, speed: float, size: int) -> None:
    """Check the playback options of :func:`animate` (before anything is simulated).

    Raises
    ------
    ParameterError
        ``fps`` outside (0, 100], ``speed`` not a finite number > 0, or ``size`` outside
        [120, 2000] pixels.
    """
    if not (0 < fps <= 100):
        raise ParameterError(f"`fps` must be in (0, 100], got {fps!r}")
    if not (speed > 0 and np.isfinite(speed)):
        raise ParameterError(f"`speed` must be a finite number > 0, got {speed!r}")
    if not (120 <= int(size) <= 2000):
        raise ParameterError(f"`size` must be in [120, 2000] pixels, got {size!r}")


def animate(
    result: SimulationResult,
    out: str | Path,
    *,
    fps: float = 20.0,
    duration_s: float | None = None,
    speed: float = 1.0,
    size: int = 480,
) -> Path:
    """Write an animated GIF of ``result`` to ``out``.

    Parameters
    ----------
    result : SimulationResult
        The run (its ``info["plant"]`` gives the link lengths).
    out : path
        The GIF file to write (written to a temporary name, then renamed).
    fps : float
        Frames per second of playback, in (0, 100].
    duration_s : float, optional
        Simulated seconds to show from t = 0 (default: the whole run).
    speed : float
        Simulated seconds per second of playback (1 = real time).
    size : int
        Width and height in pixels, in [120, 2000].

    Returns
    -------
    Path
        ``out``.
    """
    from PIL import Image, ImageDraw

    check_options(fps=fps, speed=speed, size=size)
    t = result.t
    t_end = float(t[-1]) if duration_s is None else float(duration_s)
    if not (np.isfinite(t_end) and 0 < t_end <= float(t[-1]) + 1e-9):
        raise ParameterError(
            f"`duration_s` must be in (0, {float(t[-1]):g}] s (the run), got {duration_s!r}"
        )
    plant = result.info.get("plant", {})
    l1 = float(plant.get("l1", 1.0))
    l2 = float(plant.get("l2", 0.8))
    size = int(size)
    reach = l1 + l2
    scale = 0.45 * size / reach
    c = size / 2.0

    def px(xy: np.ndarray) -> list[tuple[float, float]]:
        return [(c + x * scale, c - y * scale) for x, y in np.atleast_2d(xy)]

    times = frame_times(t_end, fps, speed)
    k_frame = np.minimum(np.searchsorted(t, times - 1e-12), t.size - 1)
    # tip trace on a grid 8x finer than the frames
    fine = np.minimum(np.searchsorted(t, np.linspace(0, t_end, 8 * times.size)), t.size - 1)
    elbow, tip = tip_path(result.q, l1, l2)
    relbow, rtip = tip_path(result.q_ref, l1, l2)
    m_ref = t <= t_end + 1e-12
    ref_idx = np.unique(np.linspace(0, int(m_ref.sum()) - 1, 2000).astype(int))
    ref_pts = px(rtip[ref_idx])
    trace_pts = px(tip[fine])

    palette = [v for rgb in _PALETTE for v in rgb]
    palette += [0] * (768 - len(palette))
    base = Image.new("P", (size, size), 0)
    base.putpalette(palette)
    d = ImageDraw.Draw(base)
    r = reach * scale
    d.ellipse((c - r, c - r, c + r, c + r), outline=1, width=1)
    d.line([(c - r, c), (c + r, c)], fill=1, width=1)
    d.line([(c, c - r), (c, c + r)], fill=1, width=1)
    d.line(ref_pts, fill=2, width=1)
    name = result.info.get("scenario", "")
    d.text((8, 8), f"{name}", fill=5)
    d.text((8, size - 34), "grey: reference tip path", fill=2)
    d.text((8, size - 20), "green: tip trace   red: reference tip", fill=6)

    lw = max(2, size // 80)
    jr = max(3, size // 100)
    frames = []
    n_fine_per_frame = 8 * times.size / max(times.size - 1, 1)
    for f, k in enumerate(k_frame):
        im = base.copy()
        d = ImageDraw.Draw(im)
        n_tr = int(min(len(trace_pts), max(1, round(f * n_fine_per_frame)) + 1))
        if n_tr >= 2:
            d.line(trace_pts[:n_tr], fill=6, width=1)
        o = (c, c)
        ge, gt = px(relbow[k])[0], px(rtip[k])[0]
        d.line([o, ge, gt], fill=8, width=max(1, lw // 2))
        e, tp = px(elbow[k])[0], px(tip[k])[0]
        d.line([o, e], fill=3, width=lw)
        d.line([e, tp], fill=4, width=lw)
        for p in (o, e):
            d.ellipse((p[0] - jr, p[1] - jr, p[0] + jr, p[1] + jr), fill=5)
        d.ellipse((tp[0] - jr, tp[1] - jr, tp[0] + jr, tp[1] + jr), fill=4)
        d.ellipse((gt[0] - 2, gt[1] - 2, gt[0] + 2, gt[1] + 2), outline=7, width=1)
        d.text((size - 110, 8), f"t = {t[k]:6.2f} s", fill=5)
        frames.append(im)

    from armlab.files import atomic_write

    duration_ms = max(20, int(round(1000.0 / fps)))
    return atomic_write(
        out,
        lambda p: frames[0].save(
            p, format="GIF", save_all=True, append_images=frames[1:], duration=duration_ms,
            loop=0, optimize=False,
        ),
    )  # fmt: skip
