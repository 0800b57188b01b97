"""The paper's figures for any run, and Table 2's BPG against LHG (matplotlib's Agg, PNG files).

:func:`plot_run` draws one engagement (one file per figure, :data:`FIGURES`):

=============  ===================================================================  ==============
file           content                                                              paper
=============  ===================================================================  ==============
horizontal     y against x: platform T solid, quadrotor C dashed                    Figs. 4, 9
vertical       z against x and z against y, same line styles                        Figs. 5, 10
yaw_rate       yaw rate psi_dot (Euler rate) and body rate r, against time          Figs. 6, 11
pitch_rate     pitch rate theta_dot and body rate q                                 Figs. 7, 12
roll_rate      roll rate phi_dot and body rate p                                    Figs. 8, 13
3d             the engagement in 3D                                                 (Fig. 2)
speed          |v_C|, |v_T| and the guidance command |v_c|                          Table 2
miss           miss distance |T - C| (log scale) and the capture radius
attitude       roll, pitch and yaw angles phi, theta, psi
rotors         rotor speeds Omega_1..4 (signed)
=============  ===================================================================  ==============

The paper plots the "yaw, pitch and roll speed components". These are read as the Euler-angle rates,
drawn solid, computed from the logged body rates with the 3-2-1 kinematics of
:mod:`quadsim.frames`. The body rates (p, q, r) are drawn dashed beside them, so that either reading
can be compared with the paper.

:func:`plot_table2` draws BPG against LHG at the three platform speeds (``quadsim table2 --plot``);
:func:`plot_table2_seeds` the distributions over seeds (``quadsim table2 --seeds N --plot``).

Only ``matplotlib.figure.Figure`` and the Agg canvas are used, never pyplot. This needs no display, leaves
the user's backend alone and is thread-safe. Units on the axes: m, s, m/s, deg, deg/s, rad/s.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from quadsim.log import Trajectory

FIGURES = ("horizontal", "vertical", "yaw_rate", "pitch_rate", "roll_rate", "3d", "speed", "miss",
           "attitude", "rotors")
TOUCHDOWN_FIGURES = ("touchdown",)  # drawn for runs of sim.mode = "touchdown" (quadsim plot adds it)
ALL_FIGURES = FIGURES + TOUCHDOWN_FIGURES
PHASE_COLOURS = ("none", "tab:orange", "tab:green", "tab:grey")  # approach (not shaded), match, descend, touchdown
PLATFORM_STYLE = dict(color="tab:blue", linestyle="-", linewidth=1.6, label="platform T")
QUAD_STYLE = dict(color="tab:red", linestyle="--", linewidth=1.6, label="quadrotor C")
LAW_STYLE = {"BPG": dict(color="tab:red", linestyle="--"), "LHG": dict(color="tab:purple", linestyle="-.")}
FIGSIZE = (6.4, 4.8)  # in
DPI = 120


def _figure(figsize: tuple[float, float] = FIGSIZE) -> Figure:
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: Path, dpi: int) -> Path:
    """Write the figure atomically (quadsim.atomic): a failed write leaves the old file as it was."""
    from quadsim.atomic import atomic_path

    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format=path.suffix.lstrip(".").lower() or "png")
    return path


def euler_rates(euler: np.ndarray, omega_b: np.ndarray) -> np.ndarray:
    """Euler-angle rates (phi_dot, theta_dot, psi_dot), rad/s, (T, 3), from angles (T, 3) rad and body
    rates (T, 3) rad/s (3-2-1 kinematics, :func:`quadsim.frames.euler_rates_s`)."""
    from quadsim.frames import euler_rates_s

    e = np.asarray(euler, float)
    w = np.asarray(omega_b, float)
    out = np.empty_like(e)
    for k in range(e.shape[0]):
        out[k] = euler_rates_s(e[k, 0], e[k, 1], w[k, 0], w[k, 1], w[k, 2])
    return out


def _mark_ends(ax: Any, traj: Trajectory, i: int, j: int) -> None:
    """Start points (circles) and the final point of both vehicles (x), on axes of components i, j."""
    ax.plot(traj.pos_T[0, i], traj.pos_T[0, j], "o", color="tab:blue", ms=5)
    ax.plot(traj.pos[0, i], traj.pos[0, j], "o", color="tab:red", ms=5)
    ax.plot(traj.pos[-1, i], traj.pos[-1, j], "x", color="k", ms=7, label="end")


def _title(ax: Any, what: str, label: str) -> None:
    ax.set_title(f"{what} — {label}" if label else what, fontsize=10)


def figure(name: str, traj: Trajectory, *, label: str = "", capture_m: float | None = None) -> Figure:
    """One figure of :data:`FIGURES` for a run, as a matplotlib Figure (Agg canvas, not saved).

    Parameters
    ----------
    name : one of :data:`FIGURES`. traj : the run's log, (T, ...) rows (world frame, SI).
    label : appended to the title, e.g. ``"LHG, 30 km/h"``.
    capture_m : m, the capture radius drawn on the miss-distance plot (None: not drawn).
    """
    if name not in ALL_FIGURES:
        raise ValueError(f"figure {name!r}: must be one of {' | '.join(ALL_FIGURES)}")
    if len(traj) < 2:
        raise ValueError(f"trajectory has {len(traj)} rows: at least 2 are needed to plot")
    if name == "touchdown":
        return _touchdown_figure(traj, label)
    t = np.asarray(traj.t, float)
    fig = _figure((9.0, 4.2) if name == "vertical" else FIGSIZE)
    if name == "horizontal":
        ax = fig.add_subplot()
        ax.plot(traj.pos_T[:, 0], traj.pos_T[:, 1], **PLATFORM_STYLE)
        ax.plot(traj.pos[:, 0], traj.pos[:, 1], **QUAD_STYLE)
        good = np.isfinite(traj.intercept).all(axis=1)
        if good.any():
            step = max(1, int(round(0.5 / max(float(np.median(np.diff(t))), 1e-9))))  # a dot per 0.5 s
            idx = np.nonzero(good)[0][::step]
            ax.plot(traj.intercept[idx, 0], traj.intercept[idx, 1], ".", color="tab:cyan", ms=4,
                    label="LHG predicted intercept")
        _mark_ends(ax, traj, 0, 1)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal", adjustable="datalim")
        _title(ax, "Horizontal engagement", label)
    elif name == "vertical":
        for k, (i, xl) in enumerate(((0, "x (m)"), (1, "y (m)"))):
            ax = fig.add_subplot(1, 2, k + 1)
            ax.plot(traj.pos_T[:, i], traj.pos_T[:, 2], **PLATFORM_STYLE)
            ax.plot(traj.pos[:, i], traj.pos[:, 2], **QUAD_STYLE)
            _mark_ends(ax, traj, i, 2)
            ax.set_xlabel(xl)
            ax.set_ylabel("z (m)")
        fig.suptitle(f"Vertical engagement — {label}" if label else "Vertical engagement", fontsize=10)
    elif name in ("yaw_rate", "pitch_rate", "roll_rate"):
        rates = euler_rates(traj.euler, traj.omega_b)
        j, sym, body, what = {"yaw_rate": (2, "ψ̇", "r", "Yaw"), "pitch_rate": (1, "θ̇", "q", "Pitch"),
                              "roll_rate": (0, "φ̇", "p", "Roll")}[name]
        ax = fig.add_subplot()
        ax.plot(t, np.degrees(rates[:, j]), color="k", linewidth=1.2, label=f"{sym} (Euler rate)")
        ax.plot(t, np.degrees(traj.omega_b[:, j]), color="tab:orange", linestyle="--", linewidth=1.0,
                label=f"{body} (body rate)")
        ax.set_xlabel("t (s)")
        ax.set_ylabel(f"{what.lower()} rate (deg/s)")
        _title(ax, f"{what} speed component", label)
    elif name == "3d":
        ax = fig.add_subplot(projection="3d")
        ax.plot(traj.pos_T[:, 0], traj.pos_T[:, 1], traj.pos_T[:, 2], **PLATFORM_STYLE)
        ax.plot(traj.pos[:, 0], traj.pos[:, 1], traj.pos[:, 2], **QUAD_STYLE)
        ax.scatter([traj.pos[-1, 0]], [traj.pos[-1, 1]], [traj.pos[-1, 2]], color="k", marker="x",
                   label="end")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        _title(ax, "Engagement in 3D", label)
    elif name == "speed":
        ax = fig.add_subplot()
        ax.plot(t, np.linalg.norm(traj.vel_T, axis=1), color="tab:blue", linestyle="-", label="|v_T|")
        ax.plot(t, np.linalg.norm(traj.vel, axis=1), color="tab:red", linestyle="--", label="|v_C|")
        vc = np.linalg.norm(traj.v_cmd, axis=1)
        if np.isfinite(vc).any():
            ax.plot(t, vc, color="0.5", linestyle=":", linewidth=1.0, label="|v_c| commanded")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("speed (m/s)")
        _title(ax, "Speed", label)
    elif name == "miss":
        ax = fig.add_subplot()
        miss = np.asarray(traj.miss, float)
        ax.semilogy(t, np.maximum(miss, 1e-4), color="k", label="miss distance |T − C|")
        if capture_m is not None:
            ax.axhline(capture_m, color="tab:green", linestyle=":", label=f"capture radius {capture_m:g} m")
        ax.annotate(f"{miss[-1]:.3f} m at {t[-1]:.2f} s", (t[-1], max(miss[-1], 1e-4)),
                    xytext=(-10, 15), textcoords="offset points", ha="right", fontsize=8)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("miss distance (m)")
        _title(ax, "Miss distance", label)
    elif name == "attitude":
        ax = fig.add_subplot()
        for j, (sym, style) in enumerate((("φ roll", "-"), ("θ pitch", "--"), ("ψ yaw", ":"))):
            ax.plot(t, np.degrees(traj.euler[:, j]), linestyle=style, label=sym)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("angle (deg)")
        _title(ax, "Attitude (3-2-1 Euler angles)", label)
    else:  # rotors
        ax = fig.add_subplot()
        for j in range(4):
            ax.plot(t, traj.omega_rotor[:, j], linewidth=1.0, label=f"Ω{j + 1}")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("rotor speed (rad/s, signed)")
        _title(ax, "Rotor speeds", label)
    for k, ax in enumerate(fig.axes):
        if name != "vertical" or k == 0:
            ax.legend(fontsize=8)
        if name != "3d":
            ax.grid(alpha=0.3)
    return fig


def _touchdown_figure(traj: Trajectory, label: str) -> Figure:
    """The touchdown mode's last seconds: height of C over the deck, the horizontal offset from its centre
    and the relative speeds, and the tilt, with the phases shaded (match, descend, touchdown)."""
    from quadsim.params import PHASES

    t = np.asarray(traj.t, float)
    ph = np.asarray(traj.phase, float)
    near = np.nonzero(ph >= 1)[0]
    k0 = max(0, int(near[0]) - 500) if near.size else 0  # from 0.5 s (at 1 ms) before the match phase
    sl = slice(k0, None)
    fig = _figure((7.2, 7.2))
    axes = [fig.add_subplot(3, 1, i + 1) for i in range(3)]
    rel = np.asarray(traj.vel, float) - np.asarray(traj.vel_T, float)
    d = np.hypot(*(np.asarray(traj.pos, float)[:, :2] - np.asarray(traj.pos_T, float)[:, :2]).T)
    q = np.asarray(traj.quat, float)
    tilt = np.degrees(np.arccos(np.clip(1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2), -1.0, 1.0)))
    axes[0].plot(t[sl], (traj.pos[:, 2] - traj.pos_T[:, 2])[sl], color="k", label="C over the deck's top")
    axes[0].set_ylabel("height (m)")
    axes[1].plot(t[sl], d[sl], color="k", label="offset from the deck's centre (m)")
    axes[1].plot(t[sl], np.hypot(rel[:, 0], rel[:, 1])[sl], color="tab:red", label="horizontal relative speed (m/s)")
    axes[1].plot(t[sl], -rel[sl, 2], color="tab:blue", linestyle="--", label="descent speed, relative (m/s)")
    axes[1].set_ylim(0.0, max(1.0, min(3.0, float(np.nanmax(d[sl])) if d[sl].size else 1.0)))
    axes[1].set_ylabel("m, m/s")
    axes[2].plot(t[sl], tilt[sl], color="k", label="tilt (deg)")
    axes[2].set_ylabel("tilt (deg)")
    axes[2].set_xlabel("t (s)")
    ts, ps = t[sl], ph[sl]
    cuts = np.nonzero(np.diff(ps) != 0)[0] + 1
    spans = [(int(a), int(b) - 1) for a, b in zip(np.r_[0, cuts], np.r_[cuts, ps.size], strict=True)]
    for ax in axes:
        named: set[int] = set()
        for a, b in spans:
            code = int(ps[a]) if np.isfinite(ps[a]) else 0
            if 1 <= code < len(PHASES):
                ax.axvspan(ts[a], ts[b], color=PHASE_COLOURS[code], alpha=0.12,
                           label=PHASES[code] if ax is axes[0] and code not in named else None)
                named.add(code)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    _title(axes[0], "Touchdown", label)
    return fig


def plot_run(traj: Trajectory, outdir: str | Path, *, label: str = "", prefix: str = "",
             capture_m: float | None = None, which: Sequence[str] = FIGURES, dpi: int = DPI) -> list[Path]:
    """Draw the figures of one engagement into ``outdir`` as ``{prefix}{name}.png`` (:func:`figure`).

    Parameters
    ----------
    traj : the run's log, (T, ...) rows (world frame, SI).
    outdir : folder, created if needed.
    label : appended to every title, e.g. ``"LHG, 30 km/h"``.
    prefix : file-name prefix, e.g. ``"conf6_"``.
    capture_m : m, the capture radius drawn on the miss-distance plot (None: not drawn).
    which : the names of :data:`FIGURES` to draw.

    Returns
    -------
    The paths written, in the order of ``which``.

    Example
    -------
    >>> import quadsim
    >>> res = quadsim.run(quadsim.build_config({"sim.t_max_s": 1.0}))
    >>> paths = quadsim.plot(res.traj, "figures/")  # doctest: +SKIP
    """
    unknown = [w for w in which if w not in ALL_FIGURES]
    if unknown:
        raise ValueError(f"figure {unknown[0]!r}: must be one of {' | '.join(ALL_FIGURES)}")
    if len(traj) < 2:
        raise ValueError(f"trajectory has {len(traj)} rows: at least 2 are needed to plot")
    outdir = Path(outdir)
    return [_save(figure(name, traj, label=label, capture_m=capture_m), outdir / f"{prefix}{name}.png", dpi)
            for name in which]


def _unpack(run: Any) -> tuple[Mapping[str, Any], Trajectory | None]:
    """A Table 2 run as (row, trajectory): a (row, traj) pair or a mapping with a ``traj`` key."""
    if isinstance(run, Mapping):
        return run, run.get("traj")
    row, traj = run
    return row, traj


def plot_table2(runs: Iterable[Any], outdir: str | Path, *, prefix: str = "table2_", dpi: int = DPI
                ) -> list[Path]:
    """Draw BPG against LHG for each platform speed (``quadsim table2 --plot DIR``).

    Parameters
    ----------
    runs : Table 2's runs, each a ``(row, trajectory)`` pair (as ``quadsim.table2.run_table2``
        returns them, zipped) or a row mapping with a ``traj`` key. A row has ``law`` (BPG | LHG) and
        ``speed_kmh``, and optionally ``t_final_s``, ``max_speed_mps``, ``paper_t_final_s`` and
        ``paper_max_speed_mps``. A trajectory may be None: that run is left out of the path plots.
    outdir : folder, created if needed.

    Returns
    -------
    Paths written: ``{prefix}horizontal.png`` (paths in the horizontal plane, one panel per speed),
    ``{prefix}miss.png`` and ``{prefix}speed.png`` (against time), and ``{prefix}summary.png``
    (engagement duration and maximum speed beside the paper's values).
    """
    items = [_unpack(r) for r in runs]
    if not items:
        raise ValueError("plot_table2: no runs")
    outdir = Path(outdir)
    speeds = sorted({float(r["speed_kmh"]) for r, _ in items})
    by = {(float(r["speed_kmh"]), str(r["law"]).upper()): (r, tr) for r, tr in items}
    laws = [law for law in ("BPG", "LHG") if any(k[1] == law for k in by)] + sorted(
        {k[1] for k in by} - {"BPG", "LHG"})
    written = []
    width = 3.6 * len(speeds) + 0.6
    for name in ("horizontal", "miss", "speed"):
        fig = _figure((width, 4.0))
        for n, v in enumerate(speeds):
            ax = fig.add_subplot(1, len(speeds), n + 1)
            longest = None
            for law in laws:
                r, tr = by.get((v, law), (None, None))
                if tr is None:
                    continue
                style = LAW_STYLE.get(law, dict(linestyle="-"))
                if longest is None or tr.t[-1] > longest.t[-1]:
                    longest = tr
                if name == "horizontal":
                    ax.plot(tr.pos[:, 0], tr.pos[:, 1], label=f"C, {law}", linewidth=1.4, **style)
                    ax.plot(tr.pos[-1, 0], tr.pos[-1, 1], "x", color=style.get("color", "k"))
                elif name == "miss":
                    ax.semilogy(tr.t, np.maximum(tr.miss, 1e-4), label=law, linewidth=1.4, **style)
                else:
                    ax.plot(tr.t, np.linalg.norm(tr.vel, axis=1), label=f"|v_C| {law}", linewidth=1.4, **style)
            if longest is not None and name == "horizontal":
                ax.plot(longest.pos_T[:, 0], longest.pos_T[:, 1], color="tab:blue", linewidth=1.6,
                        label="T (platform)", zorder=1)
                ax.set_aspect("equal", adjustable="datalim")
            if longest is not None and name == "speed":
                ax.plot(longest.t, np.linalg.norm(longest.vel_T, axis=1), color="tab:blue", linewidth=1.2,
                        label="|v_T|")
            ax.set_title(f"{v:g} km/h", fontsize=10)
            ax.set_xlabel("x (m)" if name == "horizontal" else "t (s)")
            ax.set_ylabel({"horizontal": "y (m)", "miss": "miss distance (m)", "speed": "speed (m/s)"}[name])
            ax.grid(alpha=0.3)
            if ax.lines:
                ax.legend(fontsize=7)
        fig.suptitle({"horizontal": "Table 2: horizontal engagement, BPG against LHG",
                      "miss": "Table 2: miss distance, BPG against LHG",
                      "speed": "Table 2: speed of C, BPG against LHG"}[name], fontsize=10)
        written.append(_save(fig, outdir / f"{prefix}{name}.png", dpi))
    fig = _figure((9.0, 4.0))
    metrics = (("t_final_s", "paper_t_final_s", "engagement duration (s)"),
               ("max_speed_mps", "paper_max_speed_mps", "max speed of C (m/s)"))
    for n, (key, paper_key, ylabel) in enumerate(metrics):
        ax = fig.add_subplot(1, 2, n + 1)
        x = np.arange(len(speeds))
        w = 0.8 / max(1, len(laws))
        for j, law in enumerate(laws):
            ours = [_num(by.get((v, law), ({}, None))[0].get(key)) for v in speeds]
            paper = [_num(by.get((v, law), ({}, None))[0].get(paper_key)) for v in speeds]
            colour = LAW_STYLE.get(law, {}).get("color", None)
            ax.bar(x + (j - (len(laws) - 1) / 2) * w, ours, w * 0.9, color=colour, alpha=0.8,
                   label=f"{law} quadsim")
            if any(math.isfinite(p) for p in paper):
                ax.plot(x + (j - (len(laws) - 1) / 2) * w, paper, "k_", ms=14, mew=2,
                        label=f"{law} paper")
        ax.set_xticks(x, [f"{v:g} km/h" for v in speeds])
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3, axis="y")
        ax.legend(fontsize=7)
    fig.suptitle("Table 2: quadsim (bars) against the paper (black marks)", fontsize=10)
    written.append(_save(fig, outdir / f"{prefix}summary.png", dpi))
    return written


def plot_table2_seeds(rows: Sequence[Mapping[str, Any]], records: Sequence[Sequence[Mapping[str, Any]]],
                      outdir: str | Path, *, prefix: str = "table2_seeds_", dpi: int = DPI) -> list[Path]:
    """Draw Table 2's distributions over seeds with the paper's values marked (``table2 --seeds N --plot``).

    Parameters
    ----------
    rows : the six rows of :func:`quadsim.table2.run_table2_seeds` (``law``, ``speed_kmh``,
        ``capture_rate``, ``paper_t_final_s``, ``paper_max_speed_mps``).
    records : per row, its runs' records (``status``, ``t_final_s``, ``max_speed_mps``).
    outdir : folder, created if needed.

    Returns
    -------
    Paths written: ``{prefix}distributions.png``, two panels (engagement duration t_F in s and maximum
    speed in m/s of the captured runs), one violin per configuration with its median, the paper's
    value as a black bar, and the capture rate above each violin.
    """
    if not rows or len(rows) != len(records):
        raise ValueError("plot_table2_seeds: need one list of records per row")
    fig = _figure((10.0, 4.4))
    labels = [f"{r['law']} {r['speed_kmh']:g}" for r in rows]
    x = np.arange(1, len(rows) + 1)
    for n, (key, paper_key, ylabel) in enumerate((("t_final_s", "paper_t_final_s", "t_F (s)"),
                                                  ("max_speed_mps", "paper_max_speed_mps", "max speed (m/s)"))):
        ax = fig.add_subplot(1, 2, n + 1)
        for i, (row, recs) in enumerate(zip(rows, records, strict=True)):
            vals = np.array([_num(r.get(key)) for r in recs if r.get("status") == "captured"], dtype=float)
            vals = vals[np.isfinite(vals)]
            colour = LAW_STYLE.get(str(row["law"]).upper(), {}).get("color", "tab:gray")
            if vals.size > 1 and np.ptp(vals) > 0:
                parts = ax.violinplot([vals], positions=[x[i]], widths=0.8, showmedians=True,
                                      showextrema=False)
                for body in parts["bodies"]:
                    body.set_facecolor(colour)
                    body.set_alpha(0.5)
                parts["cmedians"].set_color(colour)
            elif vals.size:
                ax.plot([x[i]] * vals.size, vals, "o", color=colour, ms=4)
            ax.plot(x[i], _num(row.get(paper_key)), "k_", ms=22, mew=2.5,
                    label="paper" if i == 0 else None)
            if n == 0:
                ax.annotate(f"{100 * _num(row.get('capture_rate')):.0f} %", (x[i], 1.0),
                            xycoords=("data", "axes fraction"), ha="center", va="bottom", fontsize=7)
        ax.set_xticks(x, labels, fontsize=8)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3, axis="y")
        ax.legend(fontsize=7, loc="upper left")
    fig.suptitle(f"Table 2 over {len(records[0])} seeds: captured runs (violins, median bar), the paper "
                 "(black), capture rate on top", fontsize=9)
    return [_save(fig, Path(outdir) / f"{prefix}distributions.png", dpi)]


def _num(v: Any) -> float:
    try:
        return float(v) if v is not None else math.nan
    except (TypeError, ValueError):
        return math.nan


__all__ = ["FIGURES", "euler_rates", "figure", "plot_run", "plot_table2", "plot_table2_seeds"]
