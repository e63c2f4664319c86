"""A map's pictures: capability against direction per phase (polar), and robot / bound.

* ``map_<phase>.png``: the map's largest survived push per direction, with the LIP
  model's map (when at hand) and the closed-form bounds (``steps`` solid, ``no_step``
  dotted) in the same polar axes; 0 degrees is forward, 90 left. ``map_polar.png``:
  all phases side by side.
* ``map_ratio.png``: direction x phase heat map of survived / ``steps`` bound.
* ``map_lip_ratio.png``: the same of the robot / the two-LIP model, pushed at the
  robot's pushed body's height (large) and at its point mass (small, in brackets).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

PHASE_TITLE = {"ds": "double support (middle)", "ss_start": "start of single support",
               "ss_mid": "middle of single support", "ss_late": "late single support (3/4)"}


def _closed(values: list[float], angles: list[float]) -> tuple[np.ndarray, np.ndarray]:
    a = np.radians(np.array([*angles, angles[0]]))
    return a, np.array([*values, values[0]], float)


def _draw(ax, result, phase: str, lip=None, legend: bool = True, lip_at=None) -> bool:
    """One phase's polar plot into ``ax``; False if the map has no cell there."""
    cells = [c for c in result.cells if c["phase"] == phase]
    if not cells:
        return False
    angles = [c["angle"] for c in cells]

    def line(values, **kw):
        ax.plot(*_closed([np.nan if v is None else v for v in values], angles), **kw)

    bounds = [c.get("lip_bound") or {} for c in cells]
    line([b.get("steps") for b in bounds], color="0.2", lw=1.2, label="LIP bound, steps")
    line([b.get("no_step") for b in bounds], color="0.5", lw=1.0, ls=":",
         label="LIP bound, no step")
    if lip is not None and lip is not result:
        other = [lip.cell(phase, a) for a in angles]
        line([None if o is None else o.get("survived") for o in other], color="tab:blue",
             marker="o", ms=3, label="two-LIP model")
    if lip_at is not None and lip_at is not result:
        other = [lip_at.cell(phase, a) for a in angles]
        line([None if o is None else o.get("survived") for o in other], color="tab:blue",
             ls="--", marker="s", ms=3,
             label=f"two-LIP model at the {lip_at.meta['push']['body']}'s height")
    line([c.get("survived") for c in cells], color="tab:red", marker="o", ms=4,
         label=f"{result.meta['model']} ({result.meta['strategy']})")
    ax.set_theta_zero_location("N")  # forward up, left to the left
    ax.set_theta_direction(1)
    ax.set_title(PHASE_TITLE.get(phase, phase), fontsize=9)
    ax.tick_params(labelsize=7)
    if legend:
        ax.legend(loc="lower center", bbox_to_anchor=(0.5, -0.35), fontsize=7, ncol=2)
    return True


def polar(result, out: Path, lip=None, lip_at=None) -> list[Path]:
    """``map_<phase>.png`` per phase and ``map_polar.png`` with all of them; the paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    phases = result.meta["phases"]
    for phase in phases:
        fig = plt.figure(figsize=(5.2, 5.2))
        ax = fig.add_subplot(projection="polar")
        if _draw(ax, result, phase, lip, lip_at=lip_at):
            fig.suptitle(f"{result.meta['scenario']}: largest 50 ms push survived [N·s]",
                         fontsize=9)
            fig.tight_layout()
            paths.append(out / f"map_{phase}.png")
            fig.savefig(paths[-1], dpi=100)
        plt.close(fig)
    fig = plt.figure(figsize=(3.4 * len(phases), 4.3))
    for k, phase in enumerate(phases):
        ax = fig.add_subplot(1, len(phases), k + 1, projection="polar")
        _draw(ax, result, phase, lip, legend=False, lip_at=lip_at)
    handles, labels = fig.axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8)
    fig.suptitle(f"{result.meta['scenario']} ({result.meta['model']}): largest 50 ms push "
                 "survived [N·s] by direction (0° forward, 90° left) and phase", fontsize=10)
    fig.tight_layout(rect=(0, 0.07, 1, 0.95))
    paths.append(out / "map_polar.png")
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)
    return paths


def _cell_grid(result, path: Path, main: np.ndarray, title: str, vmin: float, vmax: float,
               small: np.ndarray | None = None, size: tuple[float, float] = (0.75, 0.6)
               ) -> Path:
    """A direction x phase heat map of ``main`` (as %; ``small`` in brackets below)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    phases, angles = result.meta["phases"], _angles(result)
    fig, ax = plt.subplots(figsize=(1.2 + size[0] * len(angles),
                                    1.2 + size[1] * len(phases)))
    im = ax.imshow(main, vmin=vmin, vmax=vmax, cmap="RdYlGn", aspect="auto")
    for i in range(len(phases)):
        for j in range(len(angles)):
            if np.isfinite(main[i, j]):
                extra = f"\n({100 * small[i, j]:.0f}%)" if small is not None and \
                    np.isfinite(small[i, j]) else ""
                ax.text(j, i, f"{100 * main[i, j]:.0f}%{extra}", ha="center", va="center",
                        fontsize=8)
    ax.set_xticks(range(len(angles)), [f"{a:g}°" for a in angles])
    ax.set_yticks(range(len(phases)), phases)
    ax.set_xlabel("push direction from the heading (0 forward, 90 left)")
    ax.set_title(title, fontsize=9)
    fig.colorbar(im, ax=ax, fraction=0.04)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _angles(result) -> list[float]:
    return sorted({c["angle"] for c in result.cells})


def heatmap(result, path: Path) -> Path:
    """Survived / steps bound per (direction, phase)."""
    phases, angles = result.meta["phases"], _angles(result)
    grid = np.full((len(phases), len(angles)), np.nan)
    for c in result.cells:
        if c.get("robot_over_bound") is not None:
            grid[phases.index(c["phase"]), angles.index(c["angle"])] = c["robot_over_bound"]
    return _cell_grid(result, path, grid, f"{result.meta['scenario']} "
                      f"({result.meta['model']}): survived / LIP bound", 0.0, 1.0)


def lip_ratio(result, path: Path, lip=None, lip_at=None) -> Path:
    """Robot / two-LIP model per (direction, phase).

    At the pushed body's height (``lip_at``), and in brackets at the point mass (``lip``);
    whichever maps are given.
    """
    from pushsim.sim.experiments.pushmap import ratios

    phases, angles = result.meta["phases"], _angles(result)

    def grid(other) -> np.ndarray:
        g = np.full((len(phases), len(angles)), np.nan)
        per = {} if other is None else ratios(result, other)["cells"]
        for c in result.cells:
            r = per.get(f"{c['phase']} {c['angle']:g}")
            if r is not None:
                g[phases.index(c["phase"]), angles.index(c["angle"])] = r
        return g

    main, small = (grid(lip_at), grid(lip)) if lip_at is not None else (grid(lip), None)
    body = result.meta["push"].get("body") or "torso"
    what = (f"the two-LIP model pushed at the {body}'s height (at its CoM)"
            if lip_at is not None and lip is not None else
            f"the two-LIP model pushed at the {body}'s height" if lip_at is not None else
            "the two-LIP model")
    return _cell_grid(result, path, main, f"{result.meta['scenario']} "
                      f"({result.meta['strategy']}): robot / {what}", 0.5, 1.1, small,
                      size=(0.85, 0.65))
