"""Stick figures of a simulated motion: the animation (GIF) and the filmstrip of one cycle.

The robot's skeleton points (every joint origin, the trunk top, the contact points) per sample, drawn
with the colours and style of :mod:`biped_ocp.report.figures`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Literal, Sequence

import numpy as np
from matplotlib import rc_context
from matplotlib.axes import Axes
from matplotlib.lines import Line2D
from PIL import Image

from biped_ocp.report.figures import _C, _STYLE, Which, _new_figure, _save, _weight
from biped_ocp.results import PipelineResult, Trajectory

# ------------------------------------------------------------------------------------------ stick figure


def _edge_side(names: Sequence[str], edge: Sequence[int]) -> str:
    for k in edge:
        if names[k].endswith("_r"):
            return "right"
        if names[k].endswith("_l"):
            return "left"
    return "trunk"


_EDGE_WIDTH = {"left": 4.5, "right": 2.0, "trunk": 6.0}
_EDGE_ALPHA = {"left": 0.55, "right": 1.0, "trunk": 0.8}
_EDGE_ORDER = {"left": 0, "trunk": 1, "right": 2}  # left underneath, so overlapping legs both show


def _leg_sides(edges: Sequence[tuple[int, int, str]]) -> list[str]:
    """The legs drawn ("right", "left"), in legend order: a one-legged robot names only its leg."""
    present = {side for _, _, side in edges}
    return [side for side in ("right", "left") if side in present]


def _legs_caption(edges: Sequence[tuple[int, int, str]]) -> str:
    """Colour key of the legs drawn, e.g. "red: right leg, blue: left leg (drawn underneath)"."""
    words = {"right": "red: right leg", "left": "blue: left leg"}
    sides = _leg_sides(edges)
    text = ", ".join(words[s] for s in sides)
    return text + (" (drawn underneath)" if len(sides) == 2 else "")


def _skeleton(traj: Trajectory, result: PipelineResult) -> tuple[np.ndarray, np.ndarray, list[tuple[int, int, str]]]:
    names = traj.columns["skeleton_x"]
    edges = [(int(a), int(b)) for a, b in result.metadata.skeleton_edges]
    typed = sorted(((a, b, _edge_side(names, (a, b))) for a, b in edges), key=lambda e: _EDGE_ORDER[e[2]])
    return traj["skeleton_x"], traj["skeleton_z"], typed


def _base_x(traj: Trajectory) -> np.ndarray:
    names = traj.columns["skeleton_x"]
    return traj["skeleton_x"][:, names.index("base")] if "base" in names else traj["skeleton_x"].mean(axis=1)


def estimate_cycle(result: PipelineResult) -> float | None:
    """Period of the reference motion [s], or None if it does not repeat within the record.

    The period is the first lag at which the mean squared difference
    ``d(L) = mean_i |q_d(t_i + L) - q_d(t_i)|^2`` has a local minimum below 5 % of ``2 var(q_d)``
    (zero for an exactly periodic signal), refined by a parabola through the three samples
    around it.

    Parameters
    ----------
    result : PipelineResult

    Returns
    -------
    float or None
    """
    ref = result.reference
    n = ref.time.size
    if n < 8:
        return None
    x = np.asarray(ref["q_d"], dtype=float)
    scale = 2.0 * float(np.sum(np.var(x, axis=0)))
    if scale <= 0:
        return None
    lags = np.arange(1, int(0.75 * n))
    d = np.array([np.mean(np.sum((x[lag:] - x[:-lag]) ** 2, axis=1)) for lag in lags]) / scale
    cand = np.flatnonzero((d[1:-1] <= d[:-2]) & (d[1:-1] <= d[2:]) & (d[1:-1] < 0.05)) + 1
    if cand.size == 0:
        return None
    k = int(cand[0])
    den = d[k - 1] - 2.0 * d[k] + d[k + 1]
    shift = 0.5 * (d[k - 1] - d[k + 1]) / den if den > 0 else 0.0
    dt = float(ref.time[1] - ref.time[0])
    return float((lags[k] + shift) * dt)


def _setup_stick_axes(ax: Axes, title: str, xlim: tuple[float, float], zmax: float) -> None:
    ax.set_xlim(*xlim)
    ax.set_ylim(-0.06, zmax)
    ax.set_aspect("equal")
    ax.grid(False)
    ax.set_title(title)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")


def stick_animation(result: PipelineResult, path: Path, which: Which = "both", speed: float = 1.0, fps: int = 25,
                    dpi: int = 70, max_frames: int = 400) -> Path:
    """Stick-figure animation as a GIF; see :func:`stick_animations` (one GIF).

    Parameters
    ----------
    result : PipelineResult
    path : Path
        Output GIF.
    which : {"both", "elastic", "stiff"}
        Robot(s) to show; ``both`` puts them side by side.
    speed : float
        Playback speed relative to real time (1.0 real time, 0.25 slowed down four times).
    fps : int
        Frames per second of the GIF [1/s].
    dpi : int
        Resolution [dots per inch]; 60-80 keeps the file small.
    max_frames : int
        Upper bound on the number of frames (longer records are played faster than ``speed``).

    Returns
    -------
    Path
    """
    return stick_animations(result, {Path(path): speed}, which=which, fps=fps, dpi=dpi, max_frames=max_frames)[0]


def _label_font(size_px: float):
    """matplotlib's DejaVu Sans as a Pillow font (frame labels are drawn by Pillow: 20x cheaper per frame)."""
    import matplotlib
    from PIL import ImageFont

    try:
        return ImageFont.truetype(str(Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans.ttf"),
                                  max(8, round(size_px)))
    except OSError:  # pragma: no cover - matplotlib always ships the font
        return ImageFont.load_default()


def stick_animations(result: PipelineResult, outputs: dict[Path, float], which: Which = "both", fps: int = 25,
                     dpi: int = 70, max_frames: int = 400) -> list[Path]:
    """Stick-figure animations as GIFs at several playback speeds, rendering each frame once.

    Right leg red, left leg blue (drawn wider underneath, so legs moving together both show),
    trunk grey, ground line at z = 0 with ticks every 0.1 m; for a moving base the view follows
    the trunk and the ticks show the progress. Each frame shows the time and the vertical GRF per
    foot; the playback speed is in the file's caption. A frame is rendered once per record sample
    it shows, so a real-time GIF costs nothing next to a slowed-down one of the same record.

    Parameters
    ----------
    result : PipelineResult
    outputs : dict of Path -> float
        GIF path -> playback speed relative to real time (1.0 real time, 0.25 four times slower).
    which : {"both", "elastic", "stiff"}
        Robot(s) to show; ``both`` puts them side by side.
    fps : int
        Frames per second of the GIFs [1/s].
    dpi : int
        Resolution [dots per inch]; 60-80 keeps the files small.
    max_frames : int
        Upper bound on the number of frames per GIF (longer records are played faster).

    Returns
    -------
    list of Path
        In the order of ``outputs``.
    """
    trajs = [(n, t) for n, t in (("stiff", result.stiff), ("elastic", result.elastic))
             if (which == "both" or which == n) and t.time.size and "skeleton_x" in t.signals]
    if not trajs:
        raise ValueError(f"no {which} trajectory with stick-figure points to animate")
    t_end = max(float(t.time[-1]) for _, t in trajs)
    with rc_context(_STYLE):
        fig, artists = _animation_figure(result, trajs)
        frame, cache = _frame_renderer(fig, artists, dpi, _weight(result))
        sequences = []
        for path, speed in outputs.items():
            step = speed / fps
            if t_end / step > max_frames:
                step = t_end / max_frames
            sequences.append((Path(path), [frame(float(t)) for t in np.arange(0.0, t_end + 1e-12, step)]))
    return _write_gifs(sequences, list(cache.values()), fps)


#: Half the width of an animation's view [m] (the view follows a moving trunk).
_HALF_WIDTH = 0.55


def _animation_figure(result: PipelineResult, trajs: list) -> tuple:
    """The animation's figure, one axes per robot, and per axes what a frame moves: (axes, trajectory,
    skeleton x, z, trunk x, moving, ground ticks, one line per leg side, the side's segments).

    Fixed layout and fixed axis limits: the robot is drawn relative to the view centre, so no tick or
    layout recomputation per frame; one line per leg side (segments split by NaN).
    """
    zmax = max(float(np.max(t["skeleton_z"])) for _, t in trajs) + 0.14
    fig = _new_figure(figsize=(3.2 * len(trajs), 3.6))
    axes = fig.subplots(1, len(trajs), squeeze=False)
    fig.subplots_adjust(left=0.17 if len(trajs) == 1 else 0.09, right=0.98, bottom=0.16, top=0.92, wspace=0.25)
    artists = []
    for ax, (name, traj) in zip(axes[0], trajs):
        sx, sz, edges = _skeleton(traj, result)
        bx = _base_x(traj)
        moving = float(np.ptp(bx)) > 0.2
        _setup_stick_axes(ax, f"{name} robot", (-_HALF_WIDTH, _HALF_WIDTH), zmax)
        ax.set_xlabel("x - x_trunk [m]" if moving else "x [m]")
        ax.axhline(0.0, color="#6b4f2a", lw=1.5)
        ticks, = ax.plot([], [], color="#6b4f2a", lw=0.8, ls="none", marker="|", ms=6)
        sides = [side for side in _EDGE_ORDER if any(e[2] == side for e in edges)]
        lines = {side: ax.plot([], [], color=_C[side], lw=_EDGE_WIDTH[side], alpha=_EDGE_ALPHA[side],
                               solid_capstyle="round")[0] for side in sides}
        seg = {side: np.array([(a, b) for a, b, sd in edges if sd == side], dtype=int) for side in sides}
        artists.append((ax, traj, sx, sz, bx, moving, ticks, lines, seg))
    drawn = {side for *_, lines, _seg in artists for side in lines}
    handles = {"right": Line2D([], [], color=_C["right"], lw=2, label="right leg"),
               "left": Line2D([], [], color=_C["left"], lw=4, alpha=0.55, label="left leg")}
    fig.legend(handles=[handles[s] for s in ("right", "left") if s in drawn],
               loc="lower center", ncol=2, fontsize=7, frameon=False)
    return fig, artists


def _frame_renderer(fig, artists: list, dpi: int, weight: float) -> tuple:
    """``frame(t)``, the image of the animation at time ``t`` [s], and the dict of the images rendered so
    far (one per combination of record samples shown: a frame is rendered once however often it is shown).

    Blitting by hand: the static background (axes, ground, legend) is rendered once, each frame only
    redraws the moving artists onto a copy of it; the labels are drawn by Pillow.
    """
    from PIL import ImageDraw

    fig.set_dpi(dpi)
    canvas = fig.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    height = int(canvas.get_width_height()[1])
    font = _label_font(7.5 * dpi / 72.0)
    label_at = [ax.transAxes.transform((0.03, 0.97)) for ax, *_ in artists]
    cache: dict[tuple[int, ...], Any] = {}

    def frame(t: float):
        idx = tuple(min(int(np.searchsorted(traj.time, t)), traj.time.size - 1) for _, traj, *_ in artists)
        if idx in cache:
            return cache[idx]
        canvas.restore_region(background)
        texts = []
        for i, (ax, traj, sx, sz, bx, moving, ticks, lines, seg) in zip(idx, artists):
            cx = float(bx[i]) if moving else 0.0
            xt = np.arange(np.floor((cx - _HALF_WIDTH) * 10) / 10, cx + _HALF_WIDTH, 0.1)
            ticks.set_data(xt - cx, np.full_like(xt, -0.02))
            for side, line in lines.items():
                ab = seg[side]
                xs = np.column_stack([sx[i, ab[:, 0]] - cx, sx[i, ab[:, 1]] - cx, np.full(len(ab), np.nan)])
                zs = np.column_stack([sz[i, ab[:, 0]], sz[i, ab[:, 1]], np.full(len(ab), np.nan)])
                line.set_data(xs.ravel(), zs.ravel())
            stopped = " (stopped)" if t > traj.time[-1] + 1e-9 else ""
            grf = " ".join(f"{f[0]} {g / weight:.1f}" for f, g in zip(traj.columns["grf_z"], traj["grf_z"][i]))
            texts.append(f"t = {traj.time[i]:.2f} s{stopped}\nGRF [BW] {grf}")
            for artist in (ticks, *lines.values()):
                ax.draw_artist(artist)
        rgba = np.asarray(canvas.buffer_rgba())
        im = Image.fromarray(rgba[..., :3].copy())
        draw = ImageDraw.Draw(im)
        for (x, y), text in zip(label_at, texts):
            draw.multiline_text((float(x), height - float(y)), text, fill=(0, 0, 0), font=font, spacing=1)
        cache[idx] = im
        return im

    return frame, cache


def _write_gifs(sequences: list, rendered: list, fps: int) -> list[Path]:
    """Write each (path, frames) of ``sequences`` as a GIF at ``fps`` [1/s], every frame quantized once to
    one palette of 48 colours taken from the first rendered image (``rendered``: every distinct frame)."""
    palette = rendered[0].quantize(colors=48, method=Image.Quantize.MEDIANCUT)
    quantized = {id(im): im.quantize(palette=palette, dither=Image.Dither.NONE) for im in rendered}
    out = []
    for path, images in sequences:
        frames_p = [quantized[id(im)] for im in images]
        frames_p[0].save(path, format="GIF", save_all=True, append_images=frames_p[1:],
                         duration=int(round(1000.0 / fps)), loop=0, optimize=False, disposal=1)
        out.append(path)
    return out


def filmstrip_figure(result: PipelineResult, path: Path, which: Literal["elastic", "stiff"] = "elastic",
                     n_snapshots: int = 8, cycle_s: float | None = None, dpi: int = 100) -> Path:
    """Stick-figure snapshots over the last complete motion cycle, side by side.

    Each snapshot is shifted so its trunk sits at a fixed spacing; feet in contact (vertical GRF
    above 1 % of body weight) are marked with a triangle on the ground.

    Parameters
    ----------
    result : PipelineResult
    path : Path
        Output PNG.
    which : {"elastic", "stiff"}
        Robot to show; a failed elastic record falls back to the stiff robot.
    n_snapshots : int
        Snapshots per cycle.
    cycle_s : float, optional
        Cycle time [s]; default :func:`estimate_cycle`, or the whole record.
    dpi : int
        Resolution [dots per inch].

    Returns
    -------
    Path
    """
    traj = result.elastic if which == "elastic" else result.stiff
    if which == "elastic" and result.elastic.time.size < 2:
        traj, which = result.stiff, "stiff"
    t = traj.time
    cycle, span, t0, idx = _snapshot_times(traj, result, n_snapshots, cycle_s)
    sx, sz, edges = _skeleton(traj, result)
    bx = _base_x(traj)
    in_contact = _contact_marks(traj, result)
    rel = sx[idx] - bx[idx, None]  # points relative to the trunk [m]
    if not (np.all(np.isfinite(rel)) and np.all(np.isfinite(sz[idx]))):
        return _no_filmstrip(path, which, "the body points' positions are not finite numbers", dpi)
    spacing = float(np.max(rel.max(axis=1) - rel.min(axis=1))) + 0.08
    z_lo = min(-0.07, float(np.min(sz[idx])) - 0.05)  # a robot in the ground (an implausible run) is drawn there
    zmax = max(float(np.max(sz[idx])) + 0.12, z_lo + 0.2)
    x_lo = float(rel.min()) - 0.05
    x_hi = spacing * (n_snapshots - 1) + float(rel.max()) + 0.05
    ax_h = 2.4  # axes height [in]; the width follows from the equal aspect ratio
    ax_w = ax_h * (x_hi - x_lo) / (zmax - z_lo)
    if ax_w > 13.0:
        ax_h, ax_w = ax_h * 13.0 / ax_w, 13.0
    fig_w, fig_h = max(ax_w + 0.75, 6.0), ax_h + 0.65
    with rc_context(_STYLE):
        fig = _new_figure(figsize=(fig_w, fig_h))
        ax = fig.add_axes((0.5 * (fig_w - ax_w + 0.45) / fig_w, 0.1 / fig_h, ax_w / fig_w, ax_h / fig_h))
        for k, i in enumerate(idx):
            _draw_snapshot(ax, sx[i], sz[i], edges, k * spacing - float(bx[i]), in_contact(i))
            ax.text(k * spacing, zmax - 0.04, f"{t[i]:.3f} s", ha="center", fontsize=8)
        ax.axhline(0.0, color="#6b4f2a", lw=1.5)
        ax.set_xlim(x_lo, x_hi)
        ax.set_ylim(z_lo, zmax)
        ax.set_aspect("equal")
        ax.grid(False)
        ax.set_xticks([])
        ax.set_ylabel("z [m]")
        key = ", ".join(filter(None, (_legs_caption(edges), "▲ foot in contact")))
        below = " under the ground," if float(np.max(sz[idx])) < 0.0 else ""
        ax.set_title(f"{which} robot{below} over {span} ({cycle:.3f} s from t = {t0:.3f} s)\n{key}", fontsize=9)
        return _save(fig, path, dpi)


def _snapshot_times(traj: Trajectory, result: PipelineResult, n_snapshots: int,
                    cycle_s: float | None) -> tuple[float, str, float, np.ndarray]:
    """The filmstrip's window and its snapshots: the last cycle, or the whole record if shorter.

    Parameters
    ----------
    traj : Trajectory
        The robot shown.
    result : PipelineResult
        For :func:`estimate_cycle`.
    n_snapshots : int
        Snapshots per window.
    cycle_s : float or None
        Cycle time [s]; None: estimated.

    Returns
    -------
    cycle : float
        Window length [s].
    span : str
        "one cycle" or "the whole record".
    t0 : float
        Window start [s].
    idx : ndarray of int
        Sample index of each snapshot.
    """
    t = traj.time
    cycle = cycle_s or estimate_cycle(result)
    span = "one cycle"
    if cycle is None or cycle > float(t[-1] - t[0]):
        cycle, span = float(t[-1] - t[0]), "the whole record"
    t0 = float(t[-1]) - cycle
    times = t0 + cycle * np.arange(n_snapshots) / n_snapshots
    return cycle, span, t0, np.minimum(np.searchsorted(t, times), t.size - 1)


def _contact_marks(traj: Trajectory, result: PipelineResult) -> Callable[[int], list[tuple[str, list[int]]]]:
    """A function of a sample index: the contact-point indices of each foot in contact there (GRF > 1 % BW)."""
    names = traj.columns["skeleton_x"]
    feet = list(traj.columns["grf_z"])
    contact_points = list(range(list(names).index("trunk_top") + 1, len(names)))  # appended after the trunk top
    foot_points = {foot: contact_points if len(feet) == 1 else
                   [n for n in contact_points if names[n].endswith("_" + foot[0])] for foot in feet}
    thr = 0.01 * _weight(result)

    def in_contact(i: int) -> list[tuple[str, list[int]]]:
        return [(foot, foot_points[foot]) for foot in feet
                if traj.column("grf_z", foot)[i] > thr and foot_points[foot]]

    return in_contact


def _draw_snapshot(ax: Axes, x: np.ndarray, z: np.ndarray, edges: list[tuple[int, int, str]], off: float,
                   feet: list[tuple[str, list[int]]]) -> None:
    """One stick figure, its points ``x``, ``z`` [m] shifted by ``off`` [m], with a mark under each foot in contact."""
    for a, b, side in edges:
        ax.plot([x[a] + off, x[b] + off], [z[a], z[b]], color=_C[side],
                lw=_EDGE_WIDTH[side] * 0.8, alpha=_EDGE_ALPHA[side], solid_capstyle="round")
    for foot, pts in feet:
        colour = _C.get(foot, _C["trunk"])  # a foot not named right/left: the robot's grey
        ax.plot(float(np.mean(x[pts])) + off, -0.03, marker="^", color=colour, ms=6)


def _no_filmstrip(path: Path, which: str, why: str, dpi: int) -> Path:
    """A filmstrip that says why it shows no robot (a record that cannot be drawn)."""
    with rc_context(_STYLE):
        fig = _new_figure(figsize=(6.0, 1.2))
        fig.text(0.5, 0.5, f"no filmstrip of the {which} robot: {why}", ha="center", va="center", fontsize=9)
        return _save(fig, path, dpi)

