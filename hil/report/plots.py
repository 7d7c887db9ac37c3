# SPDX-License-Identifier: GPL-3.0-or-later
"""The report's figures, after the thesis's: x-y trajectories with targets, anchors and 95 %
confidence ellipses of the parts where a drone stands still (Figs. 3.9, 3.12, 4.5, 4.6), RSE over
time per drone, and the DUT's rates
(Fig. 3.10). Figures are drawn on matplotlib's Agg canvas directly (no pyplot, no global backend state); every
function writes one PNG and returns its path.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib as mpl
import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Ellipse

from emulator.types import FloatArray

CONFIDENCE = 0.95
CHI2_2DOF_95 = -2.0 * math.log(1.0 - CONFIDENCE)
"""Squared Mahalanobis radius holding 95 % of a 2-D normal distribution (chi-square, 2 dof: 5.991)."""
EXPECTED_ERROR_M = 0.10
"""The thesis's expected LPS error radius, drawn as the red dotted circle around each target."""
DPI = 110


@dataclass(frozen=True)
class EllipseShape:
    """A confidence ellipse: centre (x, y), full axis lengths and the angle of the first axis."""

    centre: tuple[float, float]
    width: float
    height: float
    angle_deg: float


@dataclass(frozen=True)
class Track:
    """One agent's positions for the trajectory plot."""

    label: str
    xy: FloatArray
    """N x 2 true positions over the run."""
    settled_xy: FloatArray
    """M x 2 positions in the settled interval (where the ellipses summarise the hover)."""
    target: tuple[float, float] | None
    settled_t: FloatArray
    """The M times (s) of ``settled_xy``."""


@dataclass(frozen=True)
class Stationary:
    """A part of a track where it stands still, with its confidence ellipse."""

    from_s: float
    to_s: float
    shape: EllipseShape


SEGMENT_S = 2.0
"""A track is judged stationary or moving in pieces of this length (s)."""
MIN_POINTS = 3
"""Fewest positions a piece holds (a sparse track's pieces are longer)."""
STATIONARY_DRIFT_M = 0.05
"""A part is stationary when the least-squares line through its positions moves less than this
over the part: a 95 % ellipse then summarises a hover. A drifting drone's ellipse would be a long
flat line along its track, meaning nothing."""


Index = npt.NDArray[np.intp]


def _drift_m(t: FloatArray, xy: FloatArray) -> float:
    """How far the least-squares line through ``xy`` over ``t`` moves from the first time to the last."""
    span = float(t[-1] - t[0])
    if span <= 0.0:
        return 0.0
    centred = t - t.mean()
    slope = (centred @ (xy - xy.mean(axis=0))) / float(centred @ centred)
    return float(np.hypot(*slope)) * span


def stationary_parts(t: FloatArray, xy: FloatArray, segment_s: float = SEGMENT_S,
                     drift_m: float = STATIONARY_DRIFT_M) -> list[Stationary]:
    """The parts of a track that get a confidence ellipse: consecutive ``segment_s`` pieces joined
    while the joined part still drifts less than ``drift_m`` (``_drift_m``); a moving piece gets none."""
    if t.size < 3:
        return []
    edges = np.arange(float(t[0]), float(t[-1]) + segment_s, segment_s)
    pieces: list[Index] = []
    for lo, hi in itertools.pairwise(edges):
        rows = np.flatnonzero((t >= lo) & (t < hi))
        if pieces and pieces[-1].size < MIN_POINTS:  # a sparse track: pieces of at least MIN_POINTS
            pieces[-1] = np.concatenate([pieces[-1], rows])
        else:
            pieces.append(rows)
    parts: list[Stationary] = []
    current: Index | None = None

    def close(rows: Index | None) -> None:
        if rows is None:
            return
        shape = confidence_ellipse(xy[rows])
        if shape is not None:
            parts.append(Stationary(float(t[rows[0]]), float(t[rows[-1]]), shape))

    for piece in pieces:
        if piece.size < MIN_POINTS or _drift_m(t[piece], xy[piece]) >= drift_m:
            close(current)
            current = None
            continue
        joined = piece if current is None else np.concatenate([current, piece])
        if current is not None and _drift_m(t[joined], xy[joined]) >= drift_m:
            close(current)
            joined = piece
        current = joined
    close(current)
    return parts


def confidence_ellipse(points: FloatArray) -> EllipseShape | None:
    """The 95 % ellipse of 2-D points assumed normal (None for fewer than 3 points)."""
    if points.shape[0] < 3:
        return None
    centre = points.mean(axis=0)
    values, vectors = np.linalg.eigh(np.cov(points, rowvar=False))
    values = np.clip(values, 0.0, None)
    width, height = 2.0 * np.sqrt(CHI2_2DOF_95 * values[::-1])
    major = vectors[:, 1]
    angle = math.degrees(math.atan2(major[1], major[0]))
    return EllipseShape((float(centre[0]), float(centre[1])), float(width), float(height), angle)


def _ellipse_patch(shape: EllipseShape, colour: str, style: str) -> Ellipse:
    return Ellipse(shape.centre, shape.width, shape.height, angle=shape.angle_deg, fill=False,
                   edgecolor=colour, linestyle=style, linewidth=1.2)


def plot_trajectories(path: Path, tracks: Sequence[Track], estimate: Track | None,
                      anchors: FloatArray | None, title: str) -> Path:
    """x-y truth of every agent, targets (x) with the 10 cm circle, 95 % ellipses of the settled
    positions where the track stands still (``stationary_parts``; a moving track's legend entry says
    it has none), the DUT's estimate scatter with its own, and the anchors (black +)."""
    fig, ax = _figure(8.5, 6.0)
    colours = mpl.rcParams["axes.prop_cycle"].by_key()["color"]
    labelled = False
    for k, track in enumerate(tracks):
        colour = colours[k % len(colours)]
        parts = stationary_parts(track.settled_t, track.settled_xy)
        moving = "" if parts or track.settled_t.size < 3 else " (moving: no ellipse)"
        ax.plot(track.xy[:, 0], track.xy[:, 1], color=colour, linewidth=1.0, label=track.label + moving)
        ax.plot(track.xy[0, 0], track.xy[0, 1], "o", color=colour, markersize=4)
        if track.target is not None:
            ax.plot(*track.target, "x", color=colour, markersize=9, markeredgewidth=2)
            ax.add_patch(Circle(track.target, EXPECTED_ERROR_M, fill=False, edgecolor="red", linestyle=":"))
        for part in parts:
            patch = _ellipse_patch(part.shape, colour, "-")
            if not labelled:
                patch.set_label("95 % ellipse of a stationary part")
                labelled = True
            ax.add_patch(patch)
    if estimate is not None:
        ax.scatter(estimate.settled_xy[:, 0], estimate.settled_xy[:, 1], s=3, color="grey", alpha=0.5,
                   label=estimate.label)
        for number, part in enumerate(stationary_parts(estimate.settled_t, estimate.settled_xy)):
            patch = _ellipse_patch(part.shape, "black", "--")
            if number == 0:
                patch.set_label("95 % ellipse of the estimate (stationary part)")
            ax.add_patch(patch)
    if anchors is not None and anchors.size:
        ax.plot(anchors[:, 0], anchors[:, 1], "+", color="black", markersize=10, label="anchors")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, linewidth=0.3)
    ax.set_title(title)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)
    return _save(fig, path)


def plot_series(path: Path, series: Mapping[str, tuple[FloatArray, FloatArray]], ylabel: str, title: str,
                reference: tuple[float, str] | None = None) -> Path:
    """Values over time, one line per label (RSE per drone, or the DUT's rates), with an optional
    horizontal reference line (value, label), e.g. the 10 cm expected error."""
    fig, ax = _figure(8.0, 4.0)
    for label, (t, values) in series.items():
        ax.plot(t, values, linewidth=1.0, label=label)
    if reference is not None:
        ax.axhline(reference[0], color="red", linestyle=":", linewidth=1.0, label=reference[1])
    ax.set_xlabel("t (s)")
    ax.set_ylabel(ylabel)
    ax.set_ylim(bottom=0.0)
    ax.grid(True, linewidth=0.3)
    ax.set_title(title)
    ax.legend(loc="best", fontsize=8)
    return _save(fig, path)


def _figure(width: float, height: float) -> tuple[Figure, Axes]:
    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    return fig, fig.add_subplot()


def _save(fig: Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=DPI, format="png")
    return path


__all__ = [
    "CHI2_2DOF_95",
    "SEGMENT_S",
    "STATIONARY_DRIFT_M",
    "EllipseShape",
    "Stationary",
    "Track",
    "confidence_ellipse",
    "plot_series",
    "plot_trajectories",
]
