# SPDX-License-Identifier: GPL-3.0-or-later
"""The profile's bar chart in the style of the thesis's Fig. 3.10: control rate and UWB receive rate
per swarm size, hybrid and p2p, the measured bars beside the thesis's.

The thesis's numbers are those its text (§3.6.2) gives; none is read off the figure (only the text
of the thesis is at hand): 4 drones ~1100 control executions/s hybrid vs ~425/s p2p, UWB reception
~600 vs ~550 packets/s; 1 drone in p2p mode: control rate 0 ("in the case only 1 drone is present,
the control rate is also 0"). The text gives nothing for 2 drones and the thesis did not measure 5.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from hil.profile.rates import THESIS, CellRates
from hil.report.plots import _save

THESIS_SETUP = (8, "thesis")
"""(anchors, P2P policy) of the thesis's experiment: the cells drawn when the sweep has them."""
COLOURS = {"hybrid": "tab:orange", "p2p": "tab:blue"}
PANELS = (("control_rate_hz", "control rate (law executions/s)"),
          ("uwb_rx_hz", "UWB receive rate (packets/s)"))


def _setup(rows: Sequence[CellRates]) -> tuple[int, str]:
    present = {(r.anchors, r.p2p_policy) for r in rows}
    return THESIS_SETUP if THESIS_SETUP in present else min(present)


def _panel(ax: Axes, rows: Sequence[CellRates], column: str, label: str) -> None:
    sizes = sorted({r.drones for r in rows})
    measured = {(r.mode, r.drones): float(getattr(r, column)) for r in rows}
    width = 0.2
    top = max([*measured.values(), *THESIS[column].values(), 1.0])
    for k, mode in enumerate(("hybrid", "p2p")):
        xs = [i + (k - 1.5) * width for i in range(len(sizes))]
        bars = ax.bar(xs, [measured.get((mode, n), 0.0) for n in sizes], width, color=COLOURS[mode],
                      label=f"{mode}, measured (SITL)")
        ax.bar_label(bars, fmt="%.0f", fontsize=6)
        thesis = [(i + (k + 0.5) * width, THESIS[column][mode, n]) for i, n in enumerate(sizes)
                  if (mode, n) in THESIS[column]]
        if thesis:
            bars = ax.bar([x for x, _ in thesis], [v for _, v in thesis], width, color="white",
                          edgecolor=COLOURS[mode], hatch="//", label=f"{mode}, thesis (text of §3.6.2)")
            ax.bar_label(bars, fmt="%.0f", fontsize=6)
    ax.set_xticks(range(len(sizes)), [f"{n} drone{'s' * (n > 1)}" for n in sizes])
    ax.set_ylabel(label)
    ax.set_ylim(0.0, 1.3 * top)
    ax.grid(True, axis="y", linewidth=0.3)
    ax.legend(loc="upper left", fontsize=7, ncol=2)


def plot_fig_3_10(rows: Sequence[CellRates], path: Path) -> Path:
    """Both panels for the thesis's set-up (8 anchors, thesis policy) or, without those cells, the
    first set-up the sweep has."""
    anchors, policy = _setup(rows)
    chosen = [r for r in rows if (r.anchors, r.p2p_policy) == (anchors, policy)]
    fig = Figure(figsize=(10.0, 4.2))
    FigureCanvasAgg(fig)
    for k, (column, label) in enumerate(PANELS):
        _panel(fig.add_subplot(1, len(PANELS), k + 1), chosen, column, label)
    fig.suptitle(f"Rates of execution and packets (cf. thesis Fig. 3.10): {anchors} anchors, P2P policy "
                 f"{policy}; no thesis bar where its text gives no number", fontsize=9)
    return _save(fig, path)


__all__ = ["plot_fig_3_10"]
