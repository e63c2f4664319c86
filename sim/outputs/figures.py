"""PNG figures of a run, after the paper's Fig. 7-9 (matplotlib, headless).

* ``timeseries.png`` (Fig. 7): push force; inclination error Delta x; virtual ZMP;
  ZMP reference vs modified ZMP (x and y); footstep change; foot x positions.
* ``push_<i>.png`` (Fig. 8, 9): the same around push i, from 0.5 s before to 2 s after,
  with the ZMP reference of the push's unpushed shadow run (sim.outputs.summary) dashed.
* ``topview.png``: footsteps as sole rectangles, ZMP reference, modified ZMP and DCM paths.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402

from pushsim.planner.support import Foot, Sole, corners  # noqa: E402
from pushsim.sim.outputs import palette  # noqa: E402
from pushsim.sim.outputs.palette import mpl  # noqa: E402
from pushsim.sim.plants.spool import release  # noqa: E402

_AXES = ("x", "y")
BUCKETS = 2000  # a line's buckets across the figure's 700 px wide axes (envelope)
PATH_POINTS = 20000  # the top view's paths: at most this many points each
ENVELOPE_SAMPLES = 50000  # samples read at a time by envelope and footholds (100 s at 500 Hz)


def envelope(t: np.ndarray, y: np.ndarray, buckets: int = BUCKETS
             ) -> tuple[np.ndarray, np.ndarray]:
    """(t, y) thinned to each bucket's least and greatest sample, in time order.

    A line drawn through them covers the pixels the full series would (BUCKETS, a few
    per pixel column), so a spike of one sample still shows. A bucket with no finite
    sample keeps one NaN (the line breaks there); shorter series are returned as they
    are. Bounds a figure's memory and drawing time whatever the run's length.
    """
    n = len(t)
    if n <= 2 * buckets:
        return t, y
    size = -(-n // buckets)  # samples per bucket, the last one short
    picked = [np.array([n - 1])] if (buckets - 1) * size >= n else []  # buckets past the end
    per = max(1, ENVELOPE_SAMPLES // size)  # buckets a pass: a long run's temporaries bounded
    for b0 in range(0, buckets, per):
        s0, s1 = b0 * size, min((b0 + per) * size, n)
        if s0 >= n:
            break
        seg = y[s0:s1]
        nb = -(-(s1 - s0) // size)
        pad = nb * size - (s1 - s0)  # only in the last bucket of the last pass
        bad = ~np.isfinite(seg)
        lo = np.r_[np.where(bad, np.inf, seg), np.full(pad, np.inf)].reshape(nb, size)
        hi = np.r_[np.where(bad, -np.inf, seg), np.full(pad, -np.inf)].reshape(nb, size)
        start = s0 + np.arange(nb) * size
        picked += [np.minimum(start + lo.argmin(axis=1), n - 1),
                   np.minimum(start + hi.argmax(axis=1), n - 1)]
    keep = np.unique(np.concatenate(picked))  # sorted: time order
    return t[keep], y[keep]


def footholds(feet: np.ndarray) -> np.ndarray:
    """The distinct rows of ``feet`` (N, 2), rounded to 0.1 mm, read a chunk at a time.

    A foothold stays for a whole stance: only the rows that differ from the one before
    are sorted out, so a long run's temporaries stay small.
    """
    rows, prev = [], None
    for c in range(0, len(feet), ENVELOPE_SAMPLES):
        part = np.round(feet[c:c + ENVELOPE_SAMPLES], 4)
        new = np.r_[prev is None or bool(np.any(part[0] != prev)),
                    np.any(part[1:] != part[:-1], axis=1)]
        rows.append(part[new])
        prev = part[-1]
        release(feet)
    return np.unique(np.concatenate(rows), axis=0) if rows else np.zeros((0, 2))


def _panels(trace, k: slice, pushes, title: str, measured: np.ndarray | None = None,
            shadow: tuple | None = None):
    t = trace.t[k]
    fig, ax = plt.subplots(7, 1, figsize=(10, 15), sharex=True)

    def line(axis, y: np.ndarray, scale: float = 1.0, **style) -> None:
        tt, yy = envelope(t, y)
        axis.plot(tt, scale * yy if scale != 1.0 else yy, **style)
        release(t, y)  # a long run's records go back to their files (pushsim.sim.plants.spool)

    line(ax[0], trace.force[k, 0], label="x", color=mpl(palette.AXIS_X))
    line(ax[0], trace.force[k, 1], label="y", color=mpl(palette.AXIS_Y))
    ax[0].set_ylabel("push force [N]")
    for i, a in enumerate(_AXES):
        color = mpl(palette.AXIS_X if i == 0 else palette.AXIS_Y)
        line(ax[1], trace.dx[k, i], 1e3, label=f"Δ{a}", color=color)
        line(ax[2], trace.virt[k, i], 1e3, label=f"Δp_virt {a}", color=color)
    ax[1].set_ylabel("inclination error\nΔx = x_des − x_act [mm]")
    ax[2].set_ylabel("virtual ZMP (37) [mm]")
    for i, a in enumerate(_AXES):
        line(ax[3 + i], trace.p_ref[k, i], label="reference (plan)",
             color=mpl(palette.ZMP_REFERENCE))
        line(ax[3 + i], trace.p_mod[k, i], label="modified (saturated)", alpha=0.8,
             color=mpl(palette.ZMP_MODIFIED))
        if measured is not None:
            line(ax[3 + i], measured[k, i], label="measured (F/T)", alpha=0.6, lw=0.8,
                 color=mpl(palette.ZMP_MEASURED))
        if shadow is not None:
            ax[3 + i].plot(shadow[0], shadow[1][:, i], color=mpl(palette.UNPUSHED), ls="--",
                           lw=1.0, label="reference, unpushed (shadow)")
        ax[3 + i].set_ylabel(f"ZMP {a} [m]")
    line(ax[5], trace.delta[k, 0], label="Δx_foot", color=mpl(palette.AXIS_X))
    line(ax[5], trace.delta[k, 1], label="Δy_foot", color=mpl(palette.AXIS_Y))
    ax[5].set_ylabel("footstep change\nof the plan [m]")
    line(ax[6], trace.feet[k, 0, 0], label="left", color=mpl(palette.LEFT))
    line(ax[6], trace.feet[k, 1, 0], label="right", color=mpl(palette.RIGHT))
    ax[6].set_ylabel("foot x [m]")
    ax[6].set_xlabel("time [s]")
    for a in ax:
        for p in pushes:
            if t[0] <= p.start <= t[-1]:
                a.axvline(p.start, color="0.6", lw=0.8, ls="--")
        a.grid(alpha=0.3)
        a.legend(loc="upper right", fontsize=7)
    fig.suptitle(title)
    # a fixed layout: tight_layout draws the whole figure once more to measure it (about
    # 1 s a figure here, a third of a run folder's figures), for margins that never change
    fig.subplots_adjust(left=0.1, right=0.98, bottom=0.04, top=0.96, hspace=0.1)
    return fig


def write_figures(trace, scenario, out: Path, model: str,
                  measured: np.ndarray | None = None) -> list[Path]:
    """Write the run's figures into ``out`` (created); returns the paths.

    ``measured``: the ZMP the F/T sensors measured (whole-body runs), drawn with the
    reference and modified ZMP.
    """
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    fig = _panels(trace, slice(None), scenario.push, f"{scenario.name} ({model})", measured)
    paths.append(out / "timeseries.png")
    fig.savefig(paths[-1], dpi=80)
    plt.close(fig)
    for i, p in enumerate(scenario.push):
        k = slice(int(np.searchsorted(trace.t, p.start - 0.5, side="left")),
                  int(np.searchsorted(trace.t, p.start + 2.0, side="right")))
        if k.stop <= k.start:
            continue
        shadow = (getattr(trace, "shadows", None) or {}).get(i)
        fig = _panels(trace, k, (p,), f"{scenario.name}: push {i} at t = {p.start:g} s, "
                      f"{p.magnitude:g} N·s", measured,
                      None if shadow is None else (shadow[0], shadow[1]))
        paths.append(out / f"push_{i}.png")
        fig.savefig(paths[-1], dpi=80)
        plt.close(fig)
    paths.append(_topview(trace, scenario, out / "topview.png"))
    return paths


def _topview(trace, scenario, path: Path) -> Path:
    feet = trace.feet.reshape(-1, 2)
    span = np.maximum(feet.max(axis=0), trace.p_ref.max(axis=0)) - \
        np.minimum(feet.min(axis=0), trace.p_ref.min(axis=0)) + 0.4
    width = 10.0
    fig, ax = plt.subplots(figsize=(width, float(np.clip(width * span[1] / span[0], 2.5, 10)) + 1))
    sole = Sole()
    for side, color in ((0, mpl(palette.LEFT)), (1, mpl(palette.RIGHT))):
        soles = [corners(Foot(float(x), float(y)), sole)
                 for x, y in footholds(trace.feet[:, side])]  # each foothold once
        # one collection, not a patch per foothold (a long walk has thousands)
        ax.add_collection(PolyCollection(soles, facecolors=color, edgecolors=color, alpha=0.12))
        release(trace.feet)
    every = max(1, -(-len(trace.t) // PATH_POINTS))  # a long run's paths, sampled
    for xy, style in ((trace.p_ref, {"label": "ZMP reference"}),
                      (trace.p_mod, {"alpha": 0.8, "label": "modified ZMP"}),
                      (trace.xi_act, {"label": "DCM (actual)"})):
        ax.plot(xy[::every, 0], xy[::every, 1], lw=1, **style)
        release(xy)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax.set_title(f"{scenario.name}: footsteps (blue left, red right), ZMP, DCM")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path
