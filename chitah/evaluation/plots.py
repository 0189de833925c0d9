"""Figures of the performance study (the analogues of the paper's Figures 7-10) and of a
release's loss funnel."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

__all__ = ["funnel_figure", "roc_figure", "tpr_theta_e_figure"]

_GROUPS = {"bright": r"bright ($z_m < 22.5$)", "faint": r"faint ($22.5 < z_m < 24$)",
           "ultrafaint": r"ultra-faint ($24 < z_m < 25.5$)"}
_MARKERS = {"1.0": "o", "4.0": "D", "7.0": "s"}


def roc_figure(result, path, title=""):
    """ROC curves per brightness group: quads thick, doubles thin; large sep solid.

    Circles, diamonds and squares mark chi2_th = 1, 4 and 7, as in the paper.
    """
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.4), sharey=True)
    colours = {"quad": "tab:red", "double": "tab:blue"}
    for ax, group in zip(axes, _GROUPS, strict=True):
        for kind, lw in (("quad", 2.6), ("double", 1.1)):
            for sep, ls in (("large", "-"), ("small", "--")):
                v = result["roc"][kind][group][sep]
                if not v["n_pos"]:
                    continue
                fpr, tpr = np.asarray(v["fpr"]), np.asarray(v["tpr"])
                label = f"{kind}s, {sep} sep. (n={v['n_pos']})"
                ax.plot(fpr, tpr, ls=ls, lw=lw, color=colours[kind], label=label)
                for m, marker in _MARKERS.items():
                    p = v["marked"][m]
                    ax.plot(p["fpr"], p["tpr"], marker=marker, ms=6, color=colours[kind],
                            mfc="white", mew=1.5, ls="none")
        ax.set_xlim(-0.02, 1.0)
        ax.set_ylim(0, 1.02)
        ax.set_xlabel("FPR")
        ax.set_title(_GROUPS[group])
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("TPR")
    axes[0].legend(loc="lower right", fontsize=8)
    for m, marker in _MARKERS.items():
        axes[2].plot([], [], marker=marker, color="k", mfc="white", ls="none",
                     label=rf"$\chi^2_{{th}} = {float(m):g}$")
    axes[2].legend(loc="lower right", fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def tpr_theta_e_figure(result, path, title=""):
    """TPR against theta_e (chi2_th = 4 quads, 1 doubles) with counts per bin below."""
    bins = np.asarray(result["theta_bins"])
    mid = 0.5 * (bins[1:] + bins[:-1])
    fig, axes = plt.subplots(2, 3, figsize=(13, 5.6), sharex=True,
                             gridspec_kw={"height_ratios": [2.2, 1]})
    for j, group in enumerate(_GROUPS):
        top, bottom = axes[0, j], axes[1, j]
        for kind, lw, col in (("quad", 2.6, "tab:red"), ("double", 1.1, "tab:blue")):
            v = result["tpr_theta_e"][kind][group]
            top.plot(mid, v["tpr"], lw=lw, color=col, marker=".", label=f"{kind}s")
            bottom.step(bins[:-1], v["n"], where="post", lw=lw, color=col)
        top.axvline(1.1, color="0.6", ls=":", lw=1)
        top.set_ylim(0, 1.02)
        top.set_title(_GROUPS[group])
        top.grid(alpha=0.3)
        bottom.set_xlabel(r"$\theta_E$ (arcsec)")
        bottom.grid(alpha=0.3)
    axes[0, 0].set_ylabel("TPR")
    axes[1, 0].set_ylabel("number")
    axes[0, 0].legend(loc="lower right", fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def funnel_figure(path, funnel, fates=(), *, title=""):
    """The loss funnel of a release: objects left after each step (left) and, for a
    simulated release, where the injected quads, doubles and duds ended (right)."""
    from ..survey.funnel import STAGES

    n = 2 if fates else 1
    fig, axes = plt.subplots(1, n, figsize=(6.5 * n, 4.2), squeeze=False)
    ax = axes[0, 0]
    names = list(funnel)
    vals = [max(funnel[k], 0.8) for k in names]
    ax.barh(range(len(names)), vals, color="tab:grey")
    for i, k in enumerate(names):
        ax.text(vals[i] * 1.05, i, f"{funnel[k]:,}", va="center", fontsize=9)
    ax.set_yticks(range(len(names)), names, fontsize=9)
    ax.invert_yaxis()
    ax.set_xscale("log")
    ax.set_xlim(right=max(vals) * 2.5)  # room for the counts
    ax.set_xlabel("objects left (log scale)")
    ax.set_title("objects after each step", fontsize=10)
    if fates:
        ax = axes[0, 1]
        kinds = [k for k in ("quad", "double", "dud") if any(f["type"] == k for f in fates)]
        colours = {"quad": "tab:red", "double": "tab:blue", "dud": "tab:grey"}
        width = 0.8 / max(len(kinds), 1)
        for j, kind in enumerate(kinds):
            c = [sum(f["type"] == kind and f["stage"] == st for f in fates) for st in STAGES]
            names = {"quad": "quads", "double": "doubles", "dud": "look-alikes (duds)"}
            ax.barh(np.arange(len(STAGES)) + (j - (len(kinds) - 1) / 2) * width, c, width,
                    color=colours[kind], label=f"injected {names[kind]} ({sum(c)})")
        ax.set_yticks(range(len(STAGES)), [f"lost: {s}" if s != "candidate" else s
                                          for s in STAGES], fontsize=9)
        ax.invert_yaxis()
        ax.set_xlabel("injected objects")
        ax.legend(fontsize=9, loc="center right")
        ax.set_title("where each injected object ended", fontsize=10)
    fig.suptitle(title or "loss funnel", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
