"""The report's figures (matplotlib, object-oriented API with the Agg canvas; no pyplot state).

* :func:`boxplots` — the paper's Fig. 4: optimality and run time until convergence by method,
  for 6 DVs (Experiment 1) and 9 DVs (Experiment 2), 2 × 2 panels, the paper's means marked.
  A far outlier is drawn at the axis edge with its value, so the boxes stay readable; the
  run-time panels share one scale.
* :func:`convergence_curves` — best feasible magnitude vs generation, median and interquartile
  band per algorithm and experiment, with the paper's convergence generations.
* :func:`design_drawings` — the brute-force and the evolutionary best designs side by side at
  the open and closed poses (the paper's Fig. 5), via :func:`uhex.viz.draw.draw_design`.
* :func:`closing_gif` — an animated GIF of a design closing the finger, open (0°, 0°) to
  closed (80°, 90°).
* :func:`report_figures` — all of them for a report's data.
"""
from __future__ import annotations

from concurrent.futures import Future
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..model.design import VARIABLES
from ..viz.draw import draw_design, legend_handles
from . import published
from .reportdata import ReportData, best_label, canon
from .stats import MEASURES

COLORS = {"bruteforce": "#7f7f7f", "ga": "#1f77b4", "bbbc": "#d62728", "de": "#2ca02c", "cmaes": "#9467bd",
          "pso": "#8c564b"}
_PAPER = dict(marker="D", ms=7, mfc="gold", mec="black", ls="")


def _figure(w: float, h: float) -> Figure:
    fig = Figure(figsize=(w, h), dpi=110)
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png", bbox_inches="tight")
    return path


def _clip_far_outliers(ax, bp, data) -> bool:
    """Limit a linear axis to the boxes and whiskers when a point lies far beyond them; draw it at the edge.

    "Far" is more than the whiskers' whole span beyond them.  Returns whether any point was clipped.
    """
    ends = np.concatenate([w.get_ydata() for w in bp["whiskers"]]) if bp["whiskers"] else np.array([])
    ends = ends[np.isfinite(ends)]
    if ends.size == 0:
        return False
    lo, hi = float(ends.min()), float(ends.max())
    span = max(hi - lo, 1e-9)
    far = [(k, v) for k, vs in enumerate(data, start=1) for v in vs if v > hi + span or v < lo - span]
    if not far:
        return False
    top, bottom = hi + 0.25 * span, lo - 0.25 * span
    ax.set_ylim(bottom, top)
    for k, v in far:
        y = top if v > hi else bottom
        ax.plot(k, y, "^" if v > hi else "v", ms=8, color="black", clip_on=False, zorder=6)
        ax.annotate(f"outlier {v:.1f}", (k, y), xytext=(6, -10 if v > hi else 4), textcoords="offset points",
                    fontsize=7)
    return True


def _mark_paper(ax, means: list[float | None]) -> list[str]:
    """The paper's mean per box: a marker inside the axis; else its value, returned for the box's label."""
    lo, hi = ax.get_ylim()
    notes = []
    for k, mean in enumerate(means, start=1):
        if mean is not None and lo <= mean <= hi:
            ax.plot(k, mean, **_PAPER, zorder=7)
        notes.append("" if mean is None or lo <= mean <= hi else
                     f"\npaper\n{mean:.6g} {'↑' if mean > hi else '↓'}")
    return notes


def boxplots(frame, panels: list[tuple[str, str, list[tuple[str, str]], published.Results | None]],
             path: Path) -> Path:
    """``panels``: (experiment key, column title, [(group, algorithm), ...], the paper's table) per column."""
    ncol = max(1, len(panels))
    fig = _figure(4.6 * ncol, 8.4)
    axes = fig.subplots(2, ncol, squeeze=False, gridspec_kw={"hspace": 0.55})
    times = frame.loc[frame["experiment"].isin([p[0] for p in panels]), "time"].to_numpy(float)
    times = times[np.isfinite(times)]
    log_time = bool(times.size and (times > 0).all() and times.max() / max(times.min(), 1e-300) > 20)
    paper_shown = clipped = False
    for j, (exp, title, groups, paper) in enumerate(panels):
        for i, measure in enumerate(MEASURES):
            ax = axes[i][j]
            data, labels, colors = [], [], []
            for g, algo in groups:
                v = frame.loc[(frame["experiment"] == exp) & (frame["group"] == g), measure].to_numpy(float)
                v = v[np.isfinite(v)]
                data.append(v if v.size else np.array([np.nan]))
                labels.append(f"{g}\n(n={v.size})")
                colors.append(COLORS.get(algo, "#333333"))
            bp = ax.boxplot(data, patch_artist=True, widths=0.55, showfliers=False)
            for patch, c in zip(bp["boxes"], colors):
                patch.set_facecolor(c)
                patch.set_alpha(0.45)
            for k, (v, c) in enumerate(zip(data, colors), start=1):
                x = np.full(v.shape, k) + np.linspace(-0.12, 0.12, v.size) if v.size > 1 else np.full(v.shape, k)
                ax.plot(x, v, "o", ms=3, color=c, alpha=0.8)
            if measure == "time" and log_time:
                ax.set_yscale("log")
            elif measure == "optimality":
                clipped |= _clip_far_outliers(ax, bp, data)
            if measure == "time" and times.size:
                ax.set_ylim(times.min() / 1.3, times.max() * 1.3) if log_time else \
                    ax.set_ylim(0.0, times.max() * 1.1)
            notes = [""] * len(groups)
            if paper is not None:
                paper_shown = True
                notes = _mark_paper(ax, [getattr(paper.get(measure, canon(g)), "mean", None) for g, _ in groups])
            ax.set_xticks(range(1, len(labels) + 1), [a + b for a, b in zip(labels, notes)], fontsize=8)
            if j == 0 or measure != "time":
                ax.set_ylabel(MEASURES[measure] + (", log scale" if measure == "time" and log_time else ""))
            if i == 0:
                ax.set_title(title)
            ax.grid(True, axis="y", alpha=0.3)
    handles = [Line2D([], [], **_PAPER, label="the paper's mean (under the box, ↑/↓, when off the axis)")] \
        if paper_shown else []
    if clipped:
        handles.append(Line2D([], [], marker="^", ls="", color="black", label="far outlier, drawn at the axis edge"))
    if handles:
        fig.legend(handles=handles, loc="lower center", ncol=2, fontsize=8, frameon=False, bbox_to_anchor=(0.5, -0.02))
    fig.suptitle("Optimality and run time until convergence by method and number of DVs\n"
                 "(the run-time panels share one scale; the paper's run times are on its own machine)", fontsize=10)
    return _save(fig, path)


def convergence_curves(series: list[tuple[str, list[tuple[str, str, int, list[list[float]]]], published.Results | None]],
                       path: Path) -> Path:
    """``series``: (panel title, [(group, algorithm, n_gen, histories)], the paper's table or None) per panel.

    A history is the best-so-far feasible magnitude per evaluated population (None/NaN before
    the first feasible design); one of n_gen + 1 entries starts at generation 0 (the initial
    population, GA), one of n_gen entries at generation 1 (BB-BC's first population), so both
    are drawn against the same generation numbers.  A run without a feasible design yet counts
    as −∞, so the median and quartiles are order statistics of monotone curves (monotone
    themselves) and are drawn from the generation at which enough runs have a feasible design.
    The paper's convergence generations (≈35 GA, ≈20 BB-BC) are dotted vertical lines, its mean
    optimality per algorithm a dashed horizontal one.
    """
    n = max(1, len(series))
    fig = _figure(5.0 * n, 4.0)
    axes = fig.subplots(1, n, squeeze=False)[0]
    for ax, (title, groups, paper) in zip(axes, series):
        for g, algo, n_gen, histories in groups:
            if not histories:
                continue
            length = max(len(h) for h in histories)
            H = np.full((len(histories), length), -np.inf)
            for k, h in enumerate(histories):
                vals = np.array([np.nan if v is None else float(v) for v in h])
                H[k, :len(h)] = np.where(np.isfinite(vals), vals, -np.inf)
                if len(h) < length and len(h):
                    H[k, len(h):] = H[k, len(h) - 1]
            if not np.isfinite(H).any():
                continue
            q25, med, q75 = (np.where(np.isfinite(q), q, np.nan)
                             for q in np.percentile(H, [25, 50, 75], axis=0, method="lower"))
            first = max(0, n_gen + 1 - length)
            x = np.arange(length) + first
            c = COLORS.get(algo, None)
            ax.plot(x, med, color=c, label=f"{g} (median of {len(histories)}; from generation {first})")
            ax.fill_between(x, q25, q75, color=c, alpha=0.25, linewidth=0)
            gen = published.CONVERGENCE_GENERATION.get(canon(algo))
            if gen is not None and gen <= n_gen:
                ax.axvline(gen, color=c, ls=":", lw=1.2, label=f"paper: {canon(algo)} converges ≈ generation {gen}")
            mean = paper.get("optimality", canon(g)) if paper is not None else None
            if mean is not None:
                ax.axhline(mean.mean, color=c, ls="--", lw=1.0, label=f"paper: {canon(g)} mean {mean.mean:g} N·mm")
        ax.set_title(title)
        ax.set_xlabel("generation (0 = GA's initial population)")
        ax.set_ylabel("best feasible |τ| (N·mm)")
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="lower right")
    fig.suptitle("Convergence: median and interquartile range over runs")
    return _save(fig, path)


def design_drawings(designs: list[tuple[str, np.ndarray]], model, path: Path,
                    poses=((0.0, 0.0), (80.0, 90.0))) -> Path | None:
    """Each (title, 9-vector) drawn at ``poses`` (degrees), side by side; None without designs."""
    if not designs:
        return None
    fig = _figure(5.4 * len(designs), 5.6)
    axes = fig.subplots(1, len(designs), squeeze=False)[0]
    for ax, (title, x) in zip(axes, designs):
        draw_design(np.asarray(x, float), model, [tuple(p) for p in poses], ax)
        ax.set_title(title, fontsize=8)
        ax.set_aspect("equal", adjustable="datalim")
    poses_text = [f"({a:g}°, {b:g}°)" for a, b in poses]
    handles = [Line2D([], [], color="black", lw=2, alpha=0.3, label=f"open pose {poses_text[0]} (faded)"),
               Line2D([], [], color="black", lw=2, label=f"closed pose {poses_text[-1]}"), *legend_handles()]
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=7, frameon=False, bbox_to_anchor=(0.5, -0.08))
    return _save(fig, path)


def closing_gif(design, model, path: Path, frames: int = 20, closed=(80.0, 90.0)) -> Path:
    """The design closing the finger from (0°, 0°) to ``closed`` in ``frames`` frames."""
    from PIL import Image

    x = np.asarray(design, float)
    # Fixed limits for every frame: those of a drawing of the open and the closed pose.
    probe = _figure(5.0, 4.6)
    pax = probe.subplots()
    draw_design(x, model, [(0.0, 0.0), tuple(closed)], pax)
    pax.relim()
    pax.autoscale_view()
    xlim, ylim = pax.get_xlim(), pax.get_ylim()
    images = []
    for t in np.linspace(0.0, 1.0, frames):
        fig = _figure(6.4, 4.2)
        ax = fig.subplots()
        pose = (float(t * closed[0]), float(t * closed[1]))
        draw_design(x, model, [pose], ax)
        ax.set_xlim(xlim)
        ax.set_ylim(ylim)
        ax.set_aspect("equal", adjustable="box")
        ax.set_title(f"q_MCP = {pose[0]:.0f}°, q_PIP = {pose[1]:.0f}°", fontsize=10)
        fig.canvas.draw()
        w, h = fig.canvas.get_width_height()
        img = Image.frombuffer("RGBA", (w, h), bytes(fig.canvas.buffer_rgba()), "raw", "RGBA", 0, 1)
        images.append(img.convert("RGB").convert("P", palette=Image.Palette.ADAPTIVE, colors=128))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(path, save_all=True, append_images=images[1:], duration=120, loop=0,
                   disposal=2, optimize=False)
    return path


# --- the report's figures -------------------------------------------------------------------

def _vector(run) -> np.ndarray:
    return np.array([run.result.best_design[v] for v in VARIABLES], dtype=float)


def _drawing_title(d: ReportData, label: str, run, key: str) -> str:
    """What a drawn design is: its kind, magnitude, whether it is certified (or holds on the finest sweep), its lengths."""
    rc, finest = d.recheck, d.recheck.steps_deg[-1]
    i = list(d.rechecked).index(key)
    holds = "certified over the whole motion" if rc.certified[i] else (
        "NOT certified; " + ("holds" if rc.feasible[finest][i] else rc.verdict(finest, i)) + f" on a {finest:g}° sweep")
    lengths = [f"{v} = {run.result.best_design[v]:.1f}" for v in VARIABLES]
    return (f"{label}: |τ| = {run.result.magnitude:.2f} N·mm\n({holds})\n"
            + ", ".join(lengths[:5]) + ",\n" + ", ".join(lengths[5:]) + " (mm)")


def report_figures(d: ReportData, fig_dir: Path, submit=None) -> dict[str, tuple[str, Path]]:
    """Every figure of the report: key → (title, path).  The drawn designs are the best of
    :attr:`ReportData.drawn` (the certified formulation where the study has it).
    ``submit(fn, *args)`` → a Future: where the best design's animation, the costliest figure, is
    made (default: here, first); the others are drawn meanwhile."""
    text = published.TEXT["figures"]
    drawings = _drawings(d, fig_dir, text, submit or _now)
    out = {}
    papers, exps = {}, []
    for v in d.views:
        for a, table in ((v.stats.methods, published.EXPERIMENT1), (v.stats.dvs, published.EXPERIMENT2)):
            if a is not None:
                papers[a.experiment] = table
                exps.append(d.study.experiment(a.experiment))
    panels = [(e.key, f"{e.space.n_var} DVs ({e.key})", [(g.name, g.algorithm) for g in e.groups], papers.get(e.key))
              for e in exps]
    if panels and not d.frame.empty:
        out["boxplots"] = (text["boxplots"], boxplots(d.frame, panels, fig_dir / "boxplots.png"))
    series = [(f"{e.key} ({e.space.n_var} DVs)",
               [(g.name, g.algorithm, g.n_gen, [r.result.history for r in d.runs
                                                if r.experiment == e.key and r.group == g.name])
                for g in e.groups if g.algorithm != "bruteforce"], papers.get(e.key)) for e in exps]
    if series and any(h for _, gs, _ in series for *_, h in gs):
        out["convergence"] = (text["convergence"], convergence_curves(series, fig_dir / "convergence.png"))
    out.update(drawings)
    for sd in d.sections:
        if sd.section.kind == "pareto" and sd.data is not None:
            from .pareto import figure

            hv = figure(sd.data, fig_dir / f"{sd.section.key}.png")
            out[f"{sd.section.key}_front"] = (text["pareto_front"].format(title=sd.section.title),
                                             hv.with_name(hv.stem + "-front.png"))
            out[f"{sd.section.key}_hypervolume"] = (text["pareto_hypervolume"].format(title=sd.section.title), hv)
        elif sd.section.kind == "fingers" and sd.data is not None:
            out.update(_finger_figures(d, sd, fig_dir, text))
    return {k: (title, path.result() if isinstance(path, Future) else path) for k, (title, path) in out.items()}


def _drawings(d: ReportData, fig_dir: Path, text: dict, submit) -> dict[str, tuple]:
    """The best designs drawn side by side, and the best one's animation as submitted."""
    designs, view = [], d.drawn
    f = view.formulation
    if "bruteforce" in view.best:
        r = view.best["bruteforce"]
        designs.append((_drawing_title(d, f"brute force ({f})", r, best_label("Brute force", f)), _vector(r)))
    if "evolutionary" in view.best:
        r = view.best["evolutionary"]
        designs.append((_drawing_title(d, f"evolutionary ({r.group}, {len(r.result.variables)} DVs, {f})", r,
                                       best_label("Evolutionary (exp. 2)", f)), _vector(r)))
    if not designs:
        return {}
    top = view.best.get("evolutionary") or view.best.get("bruteforce")
    closing = submit(closing_gif, _vector(top), d.model, fig_dir / "closing.gif")
    return {"designs": (text["designs"], design_drawings(designs, d.model, fig_dir / "designs.png")),
            "closing": (text["closing"].format(group=f"{top.group}, {f}"), closing)}


def _now(fn, *args) -> Future:
    """``fn(*args)`` here and now, as a done Future."""
    done = Future()
    done.set_result(fn(*args))
    return done


def _finger_figures(d: ReportData, sd, fig_dir: Path, text: dict) -> dict[str, tuple[str, Path]]:
    from ..model.fingers import load_population
    from ..problem.formulation import load_formulation
    from .figures_fingers import finger_figures

    p = sd.section.params
    model = load_formulation(p["formulation"]).apply(d.model)
    paths = finger_figures(fig_dir, load_population(p["fingers"]), model, sd.data.robust, sd.data.single)
    return {f"{sd.section.key}_{k}": (text[k].format(title=sd.section.title), path) for k, path in paths.items()}
