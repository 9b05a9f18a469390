"""Floor FLIP against frame time for every mode and its settings, with the Pareto front.

Each point is one configuration (a mode with its quality settings). Its FLIP is the mean floor
FLIP over the run's cases at the Pareto alphas (GGX 0.05 and 0.1 by default), each case rendered
with that alpha's parameters (ggx: `--roughness`; the paper's modes: mapping.py; peers: their
calibration table). Its frame time is `glossy bench --size 1280x1024` median on this machine,
also at those alphas (the mean of the medians; a peer's blur and ggx's resolution follow the
roughness), every configuration in the same run of the validation.

The machine is shared, so the load changes between bench runs (the mirror's median moved 2x
between two runs a minute apart). Every bench run therefore times the mirror too, and the plotted
frame time is a configuration's ratio to the mirror of its own run times the median of all the
mirror medians (`frame_ms`); the plain median is kept as `frame_ms_raw`.
"""

from __future__ import annotations

import csv
import io
from dataclasses import asdict, dataclass, field


@dataclass
class Point:
    label: str
    mode: str
    settings: str
    frame_ms: float
    flip_floor: float
    ratio_to_mirror: float | None = None
    frame_ms_raw: float | None = None
    cases: int = 0
    on_front: bool = False
    bench: list = field(default_factory=list)


def front(points: list[Point]) -> list[Point]:
    """Marks and returns the non-dominated points, fastest first: a point is dominated when
    another is at most as slow and at most as wrong, and strictly better in one of the two."""
    for p in points:
        p.on_front = not any(
            q is not p and q.frame_ms <= p.frame_ms and q.flip_floor <= p.flip_floor
            and (q.frame_ms < p.frame_ms or q.flip_floor < p.flip_floor)
            for q in points
        )
    return sorted((p for p in points if p.on_front), key=lambda p: (p.frame_ms, p.flip_floor))


COLUMNS = ["label", "mode", "settings", "frame_ms", "frame_ms_raw", "ratio_to_mirror", "flip_floor", "cases", "on_front"]


def from_bench(label: str, mode: str, settings: str, flip_floor: float, cases: int, bench: list[dict],
               mirror_ms: float) -> Point:
    """A point from its bench entries (`frame_ms`, `mirror_ms` of each run), normalised by the
    mirror: `frame_ms` = mean ratio to its run's mirror x `mirror_ms`."""
    ratio = sum(b["frame_ms"] / b["mirror_ms"] for b in bench) / len(bench)
    raw = sum(b["frame_ms"] for b in bench) / len(bench)
    return Point(label, mode, settings, ratio * mirror_ms, flip_floor, ratio, raw, cases, bench=bench)


def mirror_median(points_bench: list[list[dict]]) -> float:
    """Median of the mirror's medians over every bench run (each run counted once)."""
    runs = {}
    for bench in points_bench:
        for b in bench:
            runs[(b.get("run"), b["ggx_alpha"], b["mirror_ms"])] = b["mirror_ms"]
    xs = sorted(runs.values())
    n = len(xs)
    return xs[n // 2] if n % 2 else 0.5 * (xs[n // 2 - 1] + xs[n // 2])


def replot(report_path, out_dir) -> list[Point]:
    """Rebuilds the points of a report.json's `pareto` section (normalised as above) and writes
    pareto.png, .csv and .md into `out_dir`."""
    import json
    from pathlib import Path

    r = json.loads(Path(report_path).read_text())
    p = r["pareto"]
    m = mirror_median([x["bench"] for x in p["points"]])
    pts = [from_bench(x["label"], x["mode"], x["settings"], x["flip_floor"], x["cases"], x["bench"], m)
           for x in p["points"]]
    front(pts)
    out = Path(out_dir)
    plot(pts, out / "pareto.png", title_of(p, r["config"]))
    (out / "pareto.csv").write_text(to_csv(pts))
    (out / "pareto.md").write_text(to_markdown(pts, p["alphas"], p["bench_size"], p["adapter"], p.get("clock")))
    return pts


def title_of(p: dict, config: dict) -> str:
    return (f"floor FLIP vs Mitsuba (mean over {len(config['views'])} views x GGX "
            f"{', '.join(f'{a:g}' for a in p['alphas'])}, {config['size'][0]}x{config['size'][1]})\n"
            f"against frame time ({p['bench_size']}, {p['adapter']}, {p.get('clock') or 'default'} clock)")


def to_csv(points: list[Point]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for p in sorted(points, key=lambda p: p.frame_ms):
        d = asdict(p)
        w.writerow([f"{d[c]:.4f}" if isinstance(d[c], float) else d[c] for c in COLUMNS])
    return buf.getvalue()


def to_markdown(points: list[Point], alphas: list[float], size: str, adapter: str, clock: str | None = None) -> str:
    lines = [
        f"Floor FLIP: mean over the cases at GGX {', '.join(f'{a:g}' for a in alphas)}; frame time: "
        f"`glossy bench --size {size}` median on {adapter} ({clock or 'default'} clock), ratio to the mirror "
        "of the same bench run times the median mirror, mean over those alphas; raw: the plain median.",
        "",
        "| configuration | frame ms | raw ms | x mirror | floor FLIP | cases | Pareto front |",
        "|---|---:|---:|---:|---:|---:|:---:|",
    ]
    for p in sorted(points, key=lambda p: p.frame_ms):
        r = "-" if p.ratio_to_mirror is None else f"{p.ratio_to_mirror:.3f}"
        raw = "-" if p.frame_ms_raw is None else f"{p.frame_ms_raw:.1f}"
        lines.append(f"| {p.label} | {p.frame_ms:.1f} | {raw} | {r} | {p.flip_floor:.4f} | {p.cases} | "
                     f"{'yes' if p.on_front else ''} |")
    return "\n".join(lines) + "\n"


def plot(points: list[Point], path, title: str) -> None:
    """Scatter of every configuration (colour per mode family), the front as a step line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {"ggx": "#d62728", "mirror-fresnel": "#7f7f7f", "mirror": "#000000",
               "glossy-64": "#1f77b4", "glossy-128": "#1f77b4", "glossy-analytic": "#1f77b4",
               "gauss-fullres": "#2ca02c", "kawase-depth": "#9467bd", "accum-16": "#ff7f0e"}
    fig, ax = plt.subplots(figsize=(9, 6), dpi=110)
    fr = front(points)
    if fr:
        xs, ys = [], []
        for p in fr:
            if xs:
                xs.append(p.frame_ms)
                ys.append(ys[-1])
            xs.append(p.frame_ms)
            ys.append(p.flip_floor)
        ax.plot(xs, ys, "-", color="#d62728", alpha=0.35, lw=6, zorder=1, label="Pareto front")
    # Labels alternate above and below in order of frame time, so neighbours do not overlap.
    for i, p in enumerate(sorted(points, key=lambda q: q.frame_ms)):
        c = colours.get(p.mode, "#17becf")
        ax.scatter(p.frame_ms, p.flip_floor, s=70 if p.on_front else 40, color=c,
                   edgecolor="black" if p.on_front else "none", zorder=3)
        ax.annotate(p.label + (" (front)" if p.on_front else ""), (p.frame_ms, p.flip_floor),
                    textcoords="offset points", xytext=(5, 7 if i % 2 == 0 else -12), fontsize=8, zorder=4)
    ax.set_xscale("log")
    ax.set_xlabel("frame time, ms, log scale (glossy bench 1280x1024 median, normalised by the mirror of each bench run)")
    ax.set_ylabel("mean floor FLIP against Mitsuba (lower is better)")
    ax.set_title(title, fontsize=9, wrap=True)
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


if __name__ == "__main__":
    import sys

    for pt in replot(sys.argv[1], sys.argv[2]):
        print(f"{pt.label}: {pt.frame_ms:.1f} ms, x{pt.ratio_to_mirror:.3f} mirror, FLIP {pt.flip_floor:.4f}"
              f"{' (front)' if pt.on_front else ''}")
