"""Print a Markdown table of study results (the JSON files ``chitah study`` writes).

Usage::

    python benchmarks/summarize_study.py results/study/*.json
"""

from __future__ import annotations

import json
import sys


def row(path):
    r = json.load(open(path))
    q = r["roc"]["quad"]
    d = r["roc"]["double"]

    def m(kind, g, s, t):
        v = r["roc"][kind][g][s]["marked"][t]
        return f"{v['tpr']:.2f} / {v['fpr']:.3f}"

    return (f"| {r.get('label', path)} | {m('quad', 'bright', 'large', '4.0')} | "
            f"{m('quad', 'faint', 'large', '4.0')} | {m('quad', 'bright', 'small', '4.0')} | "
            f"{m('double', 'bright', 'large', '1.0')} | {m('double', 'faint', 'large', '1.0')} |"
            f" {q['bright']['large']['n_pos']}/{d['bright']['large']['n_pos']} |")


def main(paths):
    print("| run | quads bright large, chi2_th=4 (TPR / FPR) | quads faint large | "
          "quads bright small | doubles bright large, chi2_th=1 | doubles faint large | "
          "n (quads/doubles bright large) |")
    print("|---|---|---|---|---|---|---|")
    for p in paths:
        print(row(p))


if __name__ == "__main__":
    main(sys.argv[1:])
