"""PNG plots in the style of the paper's figures (matplotlib, no display needed)."""

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402


def save(fig, path, dpi: int) -> None:
    """Write `fig` to `path` and close it; an OSError names the plot's file (a full disk, a
    device that refuses writes): "plot report.png: cannot write: No space left on device"."""
    try:
        fig.savefig(path, dpi=dpi)
    except OSError as exc:
        raise OSError(f'plot {path}: cannot write: {exc.strerror or exc}') from None
    finally:
        plt.close(fig)


def curve_plot(curves, path, title=''):
    """Fig. 5 style: force vs stroke, one line per (label, stroke [m], force [N])."""
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for label, stroke, force in curves:
        ax.plot([s * 1e3 for s in stroke], [f * 1e-3 for f in force], marker='o', ms=3,
                label=label)
    ax.set_xlabel('stroke s = 2a, compression positive [mm]')
    ax.set_ylabel('restoring force F [kN]')
    ax.set_title(title)
    ax.grid(True, alpha=0.4)
    ax.legend()
    fig.tight_layout()
    save(fig, path, dpi=120)


def response_plot(runs, path, title=''):
    """Fig. 11/13 style: (a) stroke vs time, (b) restoring force vs stroke.

    :param runs: sequence of (label, t [s], u [m], r [N])
    """
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10.5, 4.2))
    for label, t, u, r in runs:
        ax1.plot(t, [x * 1e3 for x in u], label=label)
        ax2.plot([x * 1e3 for x in u], [f * 1e-3 for f in r], label=label)
    ax1.set_xlabel('time t [s]')
    ax1.set_ylabel('stroke u, compression positive [mm]')
    ax1.set_title('(a) displacement vs time')
    ax2.set_xlabel('stroke u [mm]')
    ax2.set_ylabel('restoring force R(u) - R(u0) [kN]')
    ax2.set_title('(b) force vs displacement')
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.4)
        if len(runs) > 1:
            ax.legend()
    fig.suptitle(title)
    fig.tight_layout()
    save(fig, path, dpi=120)


# Pixel columns of a report panel's time axis; a line keeps at most 2 points per column.
REPORT_COLUMNS = 1500


def decimate(x, y, columns: int = REPORT_COLUMNS):
    """A min/max envelope of the line (x, y) for drawing: at most 2 * `columns` points.

    The samples are cut into `columns` consecutive groups (one per pixel column when x is
    evenly spaced, as the steps of a test are); each group gives its smallest and its largest
    finite y, in their order along x. The drawn line therefore passes through every true
    extreme of every column, so no peak is shaved, and its size does not grow with the test.
    Lines shorter than 2 * `columns` points are returned whole. NaN samples are skipped.
    """
    import numpy as np

    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.size <= 2 * columns:
        return x, y
    edges = np.linspace(0, x.size, columns + 1).astype(np.int64)
    keep = []
    for a, b in zip(edges[:-1], edges[1:]):
        part = y[a:b]
        finite = np.isfinite(part)
        if not finite.any():
            continue
        idx = np.flatnonzero(finite)
        lo = a + idx[np.argmin(part[idx])]
        hi = a + idx[np.argmax(part[idx])]
        keep.extend(sorted({lo, hi}))
    keep = np.asarray(keep, dtype=np.int64)
    return x[keep], y[keep]


def report_plot(panels, text: str, path, title: str = '', columns: int = REPORT_COLUMNS) -> dict:
    """The report of a test: one panel per entry of `panels`, plus a text box.

    :param panels: sequence of (panel title, x label, y label, lines), lines a sequence of
        (label, x, y) in the units to draw; every line is drawn decimated (see `decimate`),
        as a line, never with markers.
    :param text: the summary figures and key parameters, drawn in the last cell.
    :returns: {(panel title, line label): (x, y) as drawn}, so a caller can check figures.
    """
    import math

    n = len(panels) + 1
    ncols = 2
    nrows = math.ceil(n / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(13.0, 3.6 * nrows))
    axes = list(axes.flat)
    drawn = {}
    for ax, (name, xlabel, ylabel, lines) in zip(axes, panels):
        for label, x, y in lines:
            xd, yd = decimate(x, y, columns)
            drawn[(name, label)] = (xd, yd)
            ax.plot(xd, yd, label=label, linewidth=1.0)
        ax.set_title(name, fontsize=10)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.4)
        if len(lines) > 1:
            ax.legend(fontsize=8)
    box = axes[len(panels)]
    box.axis('off')
    box.text(0.0, 1.0, text, family='monospace', fontsize=8, va='top', ha='left',
             transform=box.transAxes)
    for ax in axes[len(panels) + 1:]:
        ax.axis('off')
    fig.suptitle(title)
    fig.tight_layout()
    save(fig, path, dpi=110)
    return drawn
