"""``render()`` of the environments: the map, the MDs, the UAV's path and the global stop
(matplotlib, Agg backend, no window) as an RGB array."""

from __future__ import annotations

import numpy as np

from formulations.core.scenario import target_md

#: Figure size in inches at ``DPI`` dots per inch: a 400 x 400 image.
SIZE, DPI = 4.0, 100


def draw_mission(scenario, path: np.ndarray, glob=None) -> np.ndarray:
    """(H, W, 3) uint8: obstacles grey, MDs (marker area by their work), the target MD, the
    UAV's path from its start, and the certified global stop ``glob`` when given."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    p = scenario.params
    fig = Figure(figsize=(SIZE, SIZE), dpi=DPI)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.02, 0.02, 0.96, 0.96))
    ax.imshow(scenario.grid.blocked.T, origin="lower", extent=(0, p.S, 0, p.S), cmap="Greys", vmin=0, vmax=2.5)
    work = np.bincount(scenario.task_md, weights=scenario.c, minlength=scenario.K)
    size = 10 + 60 * work / work.max() if work.max() > 0 else np.full(scenario.K, 10.0)
    ax.scatter(*scenario.mds.T, s=size, c="tab:blue", label="MD")
    if scenario.n_tasks:
        ax.scatter(*scenario.mds[target_md(scenario)], s=120, marker="*", c="tab:orange", label="target MD")
    ax.plot(*np.asarray(path).reshape(-1, 2).T, "-", c="tab:red", lw=1.5, label="UAV path")
    ax.scatter(*np.asarray(path)[0], s=40, marker="s", c="tab:red")
    if glob is not None:
        ax.scatter(*glob.stop, s=140, marker="X", c="tab:green", label="global stop")
    ax.set_xlim(0, p.S)
    ax.set_ylim(0, p.S)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.legend(loc="upper right", fontsize=6)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[:, :, :3].copy()
