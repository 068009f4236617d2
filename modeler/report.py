"""The model report: variance table, scree plot, eigen-expression sheet.

Everything is drawn with matplotlib's Agg backend into files, so it runs
without a display.
"""

from pathlib import Path

import numpy as np

from .align import apply_similarity, similarity_align_many
from .pca import mahalanobis, project, reconstruct, reconstruction_error

__all__ = ["write_report", "variance_table", "worst_samples", "mode_measures", "measures_table"]


#: Named measurements that make modes readable: each is (label, function of a
#: shape and a name -> index lookup), in model-frame units.  They need the
#: paper38 point names (or a scheme that reuses them).
def _mid(p, ix, *names):
    return np.mean([p[ix[n]] for n in names], axis=0)


_MEASURES = (
    (
        "yaw: nose tip x − face centre x",
        lambda p, ix: p[ix["nose_tip"], 0] - _mid(p, ix, "contour_r1", "contour_l1")[0],
    ),
    (
        "pitch: (eyes→nose tip) / (nose tip→chin), vertical",
        lambda p, ix: (
            (p[ix["nose_tip"], 1] - _mid(p, ix, "pupil_r", "pupil_l")[1]) / (p[ix["chin"], 1] - p[ix["nose_tip"], 1])
        ),
    ),
    ("mouth opening: inner lips apart", lambda p, ix: p[ix["lip_inner_lower"], 1] - p[ix["lip_inner_upper"], 1]),
    ("mouth width: corner to corner", lambda p, ix: np.linalg.norm(p[ix["mouth_l_corner"]] - p[ix["mouth_r_corner"]])),
    ("jaw drop: chin below nose base", lambda p, ix: p[ix["chin"], 1] - p[ix["nose_base"], 1]),
    (
        "eye opening: lower lid − upper lid",
        lambda p, ix: np.mean([p[ix[f"eye_{s}_lower"], 1] - p[ix[f"eye_{s}_upper"], 1] for s in "rl"]),
    ),
    (
        "brow raise: upper lid − brow middle",
        lambda p, ix: np.mean([p[ix[f"eye_{s}_upper"], 1] - p[ix[f"brow_{s}_mid"], 1] for s in "rl"]),
    ),
)


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def variance_table(eigenvalues_all, m, rows=None):
    """Markdown table: mode, λ, σ, % of variance, cumulative %, kept.

    Examples
    --------
    >>> print(variance_table([3.0, 1.0], 1).splitlines()[2])
    | 1 | 3 | 1.732 | 75.00 | 75.00 | yes |
    """
    lam = np.asarray(eigenvalues_all, dtype=np.float64)
    total = lam.sum()
    cum = np.cumsum(lam) / total
    if rows is None:
        # Every kept mode, then a few more, then stop once the rest is noise.
        rows = min(len(lam), m + 7)
    out = ["| mode | λ | σ = √λ | % variance | cumulative % | kept |", "|---:|---:|---:|---:|---:|:---:|"]
    for i in range(rows):
        out.append(
            f"| {i + 1} | {lam[i]:.4g} | {np.sqrt(lam[i]):.4g} | "
            f"{100 * lam[i] / total:.2f} | {100 * cum[i]:.2f} | "
            f"{'yes' if i < m else ''} |"
        )
    if rows < len(lam):
        out.append(f"| … {len(lam) - rows} more | | | {100 * (1 - cum[rows - 1]):.2f} (together) | 100.00 | |")
    return "\n".join(out)


def mode_measures(model, scheme, k=3.0):
    """Change of each named measure from −kσ to +kσ, per mode.

    Returns
    -------
    labels : list of str
    change : (m, len(labels)) ndarray, model-frame units (the pitch ratio is
        unitless), or ``None`` when the scheme lacks the point names.
    """
    names = [p.name for p in scheme.points]
    ix = {n: i for i, n in enumerate(names)}
    labels = [lab for lab, _ in _MEASURES]
    try:
        mean = np.asarray(model.mean)
        sig = np.sqrt(np.asarray(model.eigenvalues))
        out = np.zeros((model.m, len(_MEASURES)))
        for i in range(model.m):
            hi = mean + k * sig[i] * model.eigen_expressions[i]
            lo = mean - k * sig[i] * model.eigen_expressions[i]
            out[i] = [f(hi, ix) - f(lo, ix) for _, f in _MEASURES]
    except KeyError:
        return labels, None
    return labels, out


def measures_table(model, scheme, rows=10):
    """Markdown table of `mode_measures`; '' when the scheme lacks names.

    The largest |change| of each column is bold, so the mode that carries
    head turn, nod, mouth opening ... stands out.
    """
    labels, ch = mode_measures(model, scheme)
    if ch is None:
        return ""
    ch = ch[:rows]
    best = np.argmax(np.abs(ch), axis=0)
    out = ["| mode | " + " | ".join(labels) + " |", "|---:|" + "---:|" * len(labels)]
    for i, row in enumerate(ch):
        cells = [(f"**{v:+.3f}**" if best[j] == i else f"{v:+.3f}") for j, v in enumerate(row)]
        out.append(f"| {i + 1} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def _draw_shape(ax, shape, lines, color="k", lw=1.4, dots=True):
    for line in lines:
        idx = list(line.points)
        if line.closed:
            idx.append(idx[0])
        ax.plot(shape[idx, 0], shape[idx, 1], "-", color=color, lw=lw)
    if dots:
        ax.plot(shape[:, 0], shape[:, 1], ".", color=color, ms=3)


def _setup(ax, lim):
    ax.set_xlim(-lim, lim)
    ax.set_ylim(lim, -lim)  # y down, as in images
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def scree_plot(path, eigenvalues_all, m, variance_explained):
    plt = _plt()
    lam = np.asarray(eigenvalues_all, dtype=np.float64)
    n_show = min(len(lam), max(m + 10, 20))
    frac = lam / lam.sum()
    cum = np.cumsum(frac)
    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    idx = np.arange(1, n_show + 1)
    colors = ["tab:blue" if i < m else "tab:gray" for i in range(n_show)]
    ax.bar(idx, 100 * frac[:n_show], color=colors)
    ax.set_xlabel("mode")
    ax.set_ylabel("% of variance")
    ax2 = ax.twinx()
    ax2.plot(idx, 100 * cum[:n_show], "o-", color="tab:red", ms=3)
    ax2.axhline(100 * variance_explained, color="tab:red", ls=":", lw=1)
    ax2.set_ylim(0, 101)
    ax2.set_ylabel("cumulative %", color="tab:red")
    ax.set_title(f"m = {m} modes hold {100 * variance_explained:.1f}% of the variance (blue: kept)")
    ax.set_xticks(idx if n_show <= 30 else idx[::2])
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def modes_sheet(path, model, lines, max_modes=10, k=3.0):
    """Fig. 5 of the paper: rows = modes, columns = −kσ, mean, +kσ."""
    plt = _plt()
    m = min(model.m, max_modes)
    mean = np.asarray(model.mean)
    sig = np.sqrt(np.asarray(model.eigenvalues))
    shapes = [[mean + s * k * sig[i] * model.eigen_expressions[i] for s in (-1, 0, 1)] for i in range(m)]
    lim = 1.1 * max(np.abs(np.asarray(shapes)).max(), 1.0) if m else 1.5
    rows = max(m, 1)
    fig, axes = plt.subplots(rows, 3, figsize=(6.6, 2.25 * rows), dpi=100, squeeze=False)
    for i in range(rows):
        for j in range(3):
            ax = axes[i, j]
            _setup(ax, lim)
            if i >= m:
                continue
            if j != 1:
                _draw_shape(ax, mean, lines, color="0.8", lw=0.8, dots=False)
            _draw_shape(ax, shapes[i][j], lines, color=("tab:blue", "k", "tab:red")[j])
            if i == 0:
                ax.set_title((f"−{k:g}σ", "mean", f"+{k:g}σ")[j])
        frac = model.eigenvalues[i] / np.sum(model.eigenvalues_all) if i < m else 0
        axes[i, 0].set_ylabel(
            f"mode {i + 1}\nσ={sig[i]:.3f}\n{100 * frac:.1f}%" if i < m else "", rotation=0, ha="right", va="center"
        )
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def worst_samples(model, points, count=8):
    """Score shapes against the model.

    Returns
    -------
    aligned : (N, n, 2) ndarray
    e : (N, m) ndarray
    dist : (N,) ndarray
        Mahalanobis distance over the kept modes.
    err : (N,) ndarray
        RMS reconstruction error, model-frame units.
    """
    pts = np.asarray(points, dtype=np.float64)
    ts = similarity_align_many(pts, model.mean, model.weights)
    aligned = np.stack([apply_similarity(p, t) for p, t in zip(pts, ts)])
    e = project(aligned, model)
    dist = mahalanobis(e, model.eigenvalues)
    err = reconstruction_error(aligned, model)
    return aligned, e, dist, err


def _worst_sheet(path, model, lines, aligned, e, picks, labels):
    plt = _plt()
    cols = 4
    rows = max(1, (len(picks) + cols - 1) // cols)
    lim = 1.15 * max(np.abs(aligned[picks]).max() if len(picks) else 1.0, 1.0)
    fig, axes = plt.subplots(rows, cols, figsize=(2.3 * cols, 2.8 * rows), dpi=100, squeeze=False)
    for ax in axes.ravel():
        _setup(ax, lim)
        ax.axis("off")
    for ax, j, lab in zip(axes.ravel(), picks, labels):
        ax.axis("on")
        _setup(ax, lim)
        _draw_shape(ax, reconstruct(e[j], model), lines, color="tab:green", lw=1.0, dots=False)
        _draw_shape(ax, aligned[j], lines, color="k", lw=1.0)
        ax.set_title(lab, fontsize=7)
    fig.suptitle("black: sample (aligned); green: its reconstruction from the kept modes", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _spread(order, ids, count, gap=25):
    """The first `count` of `order`, skipping frames within `gap` of a pick
    from the same video: the worst samples of a track come in runs of
    neighbouring frames, and one of each run says as much as all of them.

    Examples
    --------
    >>> _spread([0, 1, 2, 3], ["v#10", "v#12", "w#11", "v#90"], 3)
    [0, 2, 3]
    """
    picks, seen = [], []
    for j in order:
        stem, _, frame = str(ids[j]).partition("#")
        f = int(frame) if frame.isdigit() else None
        if f is not None and any(s == stem and abs(f - g) <= gap for s, g in seen):
            continue
        picks.append(int(j))
        if f is not None:
            seen.append((stem, f))
        if len(picks) == count:
            break
    return picks


def write_report(model, out_dir, scheme, samples=None, model_name="model", count=8):
    """Write the report files into `out_dir`; return the list of files."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    lam = np.asarray(model.eigenvalues_all)
    var = float(np.sum(model.eigenvalues) / lam.sum())
    files = []
    table = variance_table(lam, model.m)
    (out / "variance.md").write_text(
        f"# Variance of {model_name}\n\n{model.sample_count} samples, "
        f"scheme {scheme.name} ({scheme.n} points), m = {model.m} modes "
        f"holding {100 * var:.2f}% of the variance.\n\n{table}\n"
    )
    files.append("variance.md")
    scree_plot(out / "scree.png", lam, model.m, var)
    files.append("scree.png")
    modes_sheet(out / "modes.png", model, scheme.lines)
    files.append("modes.png")

    idx = [
        f"# Expression model report: {model_name}",
        "",
        f"- scheme: {scheme.name} ({scheme.n} points)",
        f"- samples: {model.sample_count}",
        f"- modes kept: m = {model.m}, holding {100 * var:.2f}% of the variance",
        "",
        "## Eigen-expressions",
        "",
        "Rows are modes; columns show the mean moved by −3σ, 0 and +3σ along each (grey: the mean, for comparison).",
        "",
        "![modes](modes.png)",
        "",
    ]
    mt = measures_table(model, scheme)
    if mt:
        idx += [
            "What each mode does, from −3σ to +3σ (model-frame units; "
            "the mean face has RMS radius 1; bold: the mode that changes "
            "that measure most):",
            "",
            mt,
            "",
        ]
    idx += ["## Variance", "", "![scree](scree.png)", "", table, ""]
    if samples is not None:
        aligned, e, dist, err = worst_samples(model, samples.points)
        by_dist = _spread(np.argsort(-dist), samples.ids, count)
        by_err = _spread(np.argsort(-err), samples.ids, count)
        _worst_sheet(
            out / "worst_mahalanobis.png",
            model,
            scheme.lines,
            aligned,
            e,
            by_dist,
            [f"{samples.ids[j]}\nD={dist[j]:.2f}" for j in by_dist],
        )
        _worst_sheet(
            out / "worst_reconstruction.png",
            model,
            scheme.lines,
            aligned,
            e,
            by_err,
            [f"{samples.ids[j]}\nerr={err[j]:.4f}" for j in by_err],
        )
        files += ["worst_mahalanobis.png", "worst_reconstruction.png"]
        # Mahalanobis over m modes: chi with m degrees of freedom, mean ~ √m.
        idx += [
            "## Worst-explained samples",
            "",
            f"{len(dist)} samples scored.  Mahalanobis distance over the "
            f"{model.m} kept modes (median {np.median(dist):.2f}; about "
            f"√m = {np.sqrt(model.m):.2f} is typical); reconstruction "
            f"error is the RMS point distance to the reconstruction, in "
            f"model-frame units (the mean face has RMS radius 1; median "
            f"{np.median(err):.4f}).  Neighbouring frames of one video "
            f"are shown once (the worst of each run).",
            "",
            "### By Mahalanobis distance",
            "",
            "| sample | source | Mahalanobis | reconstruction error |",
            "|---|---|---:|---:|",
        ]
        idx += [f"| {samples.ids[j]} | {samples.sources[j]} | {dist[j]:.3f} | {err[j]:.4f} |" for j in by_dist]
        idx += [
            "",
            "![worst by Mahalanobis](worst_mahalanobis.png)",
            "",
            "### By reconstruction error",
            "",
            "| sample | source | Mahalanobis | reconstruction error |",
            "|---|---|---:|---:|",
        ]
        idx += [f"| {samples.ids[j]} | {samples.sources[j]} | {dist[j]:.3f} | {err[j]:.4f} |" for j in by_err]
        idx += ["", "![worst by reconstruction](worst_reconstruction.png)", ""]
    (out / "index.md").write_text("\n".join(idx))
    files.append("index.md")
    return files
