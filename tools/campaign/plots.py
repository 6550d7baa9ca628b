"""One PNG per criterion: every run's figure per grid cell (a strip over a box), the pass threshold drawn."""

from __future__ import annotations

import math
import re
from pathlib import Path

from .table import criteria_of


def plot_criteria(rows: list[dict], out_dir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cells = list(dict.fromkeys(r["cell"] for r in rows))
    paths = []
    for name, limits in criteria_of(rows).items():
        fig, ax = plt.subplots(figsize=(max(4.0, 1.2 * len(cells) + 2), 4.0))
        data = [[r[name] for r in rows if r["cell"] == c and _finite(r.get(name))] for c in cells]
        ax.boxplot([d if d else [math.nan] for d in data], widths=0.5, showfliers=False)
        for i, cell in enumerate(cells, start=1):
            group = [r for r in rows if r["cell"] == cell and _finite(r.get(name))]
            xs = [i + 0.12 * ((k % 5) - 2) / 2 for k in range(len(group))]
            colours = ["tab:green" if r.get(f"{name}_ok") else "tab:red" for r in group]
            ax.scatter(xs, [r[name] for r in group], c=colours, s=16, zorder=3)
        for key, style in (("max", "--"), ("min", ":")):
            if key in limits:
                ax.axhline(limits[key], color="k", linestyle=style, linewidth=1, label=f"pass {key} {limits[key]:g}")
        ax.set_xticks(range(1, len(cells) + 1), [c.replace(" ", "\n") for c in cells], fontsize=7)
        ax.set_ylabel(name)
        ax.set_title(f"{name}: {sum(len(d) for d in data)} runs (green pass, red fail)", fontsize=9)
        ax.legend(fontsize=7, loc="best")
        fig.tight_layout()
        path = Path(out_dir) / f"{re.sub(r'[^A-Za-z0-9_.-]', '_', name)}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
