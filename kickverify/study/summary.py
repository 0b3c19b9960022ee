"""A sweep's rows as figures: ``summary.json`` and ``figures/*.png``.

- ``groups``: per kick and replay mode (``analytic/fixed-trunk``), and per grid point, the
  replayed distance along the kick (mean, SD, min, max, 5/50/95 % quantiles, as the paper's
  Table I), the ball speed along the kick, the share of runs that fell, the failures;
- ``sensitivity``: per kick/mode and swept input, the least-squares slope of the distance against
  the input (m per unit of the input) and the correlation;
- ``ratio``: per grid point, replay mode and optimum in the sweep, the analytic kick's distance over
  the optimum's (runs paired by grid point and sample: the same errors for both).
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np

from kickverify.io import write_atomic
from kickverify.study.compare import ANALYTIC

HEADLINE = "replay.distance"


def _stats(values) -> dict | None:
    x = np.array([v for v in values if v is not None and math.isfinite(v)], float)
    if not len(x):
        return None
    return dict(n=int(len(x)), mean=float(x.mean()), sd=float(x.std(ddof=1)) if len(x) > 1 else 0.0,
                min=float(x.min()), max=float(x.max()), p5=float(np.quantile(x, 0.05)),
                p50=float(np.quantile(x, 0.5)), p95=float(np.quantile(x, 0.95)))


def _group(rows) -> dict:
    ok = [r for r in rows if r["status"] == "ok"]
    return dict(runs=len(rows), failed=len(rows) - len(ok), distance=_stats(r[HEADLINE] for r in ok),
                ball_speed=_stats(r["replay.ball_speed"] for r in ok),
                fell_fraction=(sum(bool(r["replay.fell"]) for r in ok) / len(ok)) if ok else None)


def _label(r) -> str:
    return f"{r['kick']}/{r['mode']}"


def _column(name: str) -> str:
    """The row column of a swept variable (robot.restitution lands in spec.restitution)."""
    return "spec.restitution" if name == "robot.restitution" else name


def summarize(sweep, rows: list[dict], ran_now: int = 0) -> dict:
    from kickverify.study.compare import _versions

    labels = list(dict.fromkeys(_label(r) for r in rows))
    points = sweep.points()
    out = dict(sweep=sweep.describe(), versions=_versions(),
               runs=dict(total=len(sweep.runs()), recorded=len(rows), ok=sum(r["status"] == "ok" for r in rows),
                         failed=sum(r["status"] != "ok" for r in rows), ran_now=ran_now))
    out["groups"] = {lab: _group([r for r in rows if _label(r) == lab]) for lab in labels}
    out["points"] = [dict(point=i, values=p, groups={lab: _group([r for r in rows if r["point"] == i and _label(r) == lab])
                                                     for lab in labels})
                     for i, p in enumerate(points)]
    sens = {}
    for lab in labels:
        ok = [r for r in rows if r["status"] == "ok" and _label(r) == lab and r[HEADLINE] is not None]
        sens[lab] = {}
        for name in sweep.variables:
            x = np.array([r[_column(name)] for r in ok], float)
            y = np.array([r[HEADLINE] for r in ok], float)
            if len(x) < 3 or np.ptp(x) == 0:
                continue
            slope = float(np.polyfit(x, y, 1)[0])
            corr = float(np.corrcoef(x, y)[0, 1]) if np.ptp(y) > 0 else 0.0
            sens[lab][name] = dict(slope=slope, correlation=corr, n=int(len(x)))
    out["sensitivity"] = sens
    out["ratio"] = ratios(rows)
    out["failures"] = [dict(run_id=r["run_id"], kick=r["kick"], mode=r["mode"], point=r["point"],
                            sample=r["sample"], error=r["error"]) for r in rows if r["status"] != "ok"][:50]
    return out


def ratios(rows: list[dict]) -> list[dict]:
    """Analytic over optimal replayed distance per (point, mode, optimum), paired by sample."""
    by = {}
    for r in rows:
        if r["status"] == "ok" and r[HEADLINE] is not None:
            by[(r["point"], r["sample"], r["mode"], r["kick"])] = r[HEADLINE]
    optima = sorted({k[3] for k in by} - {ANALYTIC})
    out = []
    for point in sorted({k[0] for k in by}):
        for mode in sorted({k[2] for k in by}):
            for o in optima:
                pairs = [(v, by.get((p, s, m, o))) for (p, s, m, k), v in by.items()
                         if p == point and m == mode and k == ANALYTIC]
                ratio = [a / b for a, b in pairs if b]
                if ratio:
                    out.append(dict(point=point, mode=mode, optimum=o, ratio=_stats(ratio)))
    return out


# ------------------------------------------------------------------------------------ figures
def _save(fig, path: Path) -> None:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    write_atomic(path, buf.getvalue())


def _point_label(sweep, values: dict) -> str:
    return ", ".join(f"{k.split('.', 1)[1]}={v:g}" if isinstance(v, float) else f"{k.split('.', 1)[1]}={v}"
                     for k, v in values.items()) or "all"


def write_figures(d: Path, sweep, rows: list[dict]) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d.mkdir(exist_ok=True)
    made = []
    ok = [r for r in rows if r["status"] == "ok" and r[HEADLINE] is not None]
    labels = list(dict.fromkeys(_label(r) for r in rows))
    points = sweep.points()
    if ok:
        # 1. distance distributions per kick (and grid point)
        fig, axes = plt.subplots(len(labels), 1, figsize=(max(6, 0.9 * len(points) + 3), 2.8 * len(labels)),
                                 squeeze=False)
        for ax, lab in zip(axes[:, 0], labels):
            data = [[r[HEADLINE] for r in ok if _label(r) == lab and r["point"] == i] for i in range(len(points))]
            keep = [i for i, x in enumerate(data) if x]
            if keep:
                ax.boxplot([data[i] for i in keep], showmeans=True)
                ax.set_xticks(range(1, len(keep) + 1), [_point_label(sweep, points[i]) for i in keep],
                              rotation=30 if len(keep) > 4 else 0, ha="right" if len(keep) > 4 else "center",
                              fontsize=8)
            ax.set_title(f"{lab}: ball distance along the kick (replayed)", fontsize=9)
            ax.set_ylabel("distance (m)")
            ax.grid(alpha=0.3)
        fig.tight_layout()
        _save(fig, d / "distance_distributions.png")
        plt.close(fig)
        made.append("figures/distance_distributions.png")
        # 2. sensitivity: distance against every swept input
        names = [n for n in sweep.variables if len({r[_column(n)] for r in ok}) > 1]
        if names:
            fig, axes = plt.subplots(1, len(names), figsize=(3.6 * len(names), 3.2), squeeze=False)
            for ax, name in zip(axes[0], names):
                for lab in labels:
                    sel = [r for r in ok if _label(r) == lab]
                    ax.plot([r[_column(name)] for r in sel], [r[HEADLINE] for r in sel], ".", alpha=0.6, label=lab)
                ax.set_xlabel(name)
                ax.set_ylabel("distance (m)")
                ax.grid(alpha=0.3)
            axes[0][0].legend(fontsize=7)
            fig.suptitle("sensitivity of the replayed distance to each swept input", fontsize=9)
            fig.tight_layout()
            _save(fig, d / "sensitivity.png")
            plt.close(fig)
            made.append("figures/sensitivity.png")
        # 3. the analytic/optimal ratio over the swept range
        rat = ratios(rows)
        grid = list(sweep.grid)
        if rat and grid:
            x_name = grid[0]
            fig, ax = plt.subplots(figsize=(6, 3.6))
            series = {}
            for item in rat:
                values = points[item["point"]]
                rest = {k: v for k, v in values.items() if k != x_name}
                key = (item["optimum"], item["mode"], _point_label(sweep, rest) if rest else "")
                series.setdefault(key, []).append((values[x_name], item["ratio"]["mean"], item["ratio"]["sd"]))
            for (o, mode, rest), pts in series.items():
                pts.sort()
                ax.errorbar([p[0] for p in pts], [p[1] for p in pts], yerr=[p[2] for p in pts], marker="o", capsize=3,
                            label=f"vs {o} ({mode}){', ' + rest if rest else ''}")
            ax.axhline(1.0, color="k", lw=0.8)
            ax.set_xlabel(x_name)
            ax.set_ylabel("analytic / optimal distance")
            ax.legend(fontsize=7)
            ax.grid(alpha=0.3)
            fig.tight_layout()
            _save(fig, d / "ratio.png")
            plt.close(fig)
            made.append("figures/ratio.png")
    return made
