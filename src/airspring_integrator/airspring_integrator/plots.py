"""PNG plots in the style of the paper's figures (matplotlib, no display needed)."""

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402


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
    fig.savefig(path, dpi=120)
    plt.close(fig)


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
    fig.savefig(path, dpi=120)
    plt.close(fig)
