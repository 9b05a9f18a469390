"""`scripts/validate`: export each view, path-trace references, render our modes, compare with FLIP,
calibrate the GGX mapping on the `paper` view, and write report.json, report.md and pictures.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import compare, export, mapping, reference

CALIBRATION_VIEW = "paper"
#: Modes of ours; the peers are added when `glossy render --mode` knows them.
OUR_MODES = ["mirror", "glossy-64", "glossy-128", "glossy-analytic"]
PEER_MODES = ["gauss-fullres", "kawase-depth", "accum-16"]


@dataclass
class Config:
    """What one run measures."""

    size: tuple[int, int]
    spp: int
    views: list[str]
    ggx_alphas: list[float]
    fade_grid: list[float]
    custom: tuple[str, str] | None = None
    calibration_mode: str = "glossy-128"
    seeds: tuple[int, int] = (1, 2)
    extra: dict = field(default_factory=dict)


def quick_config() -> Config:
    return Config(
        size=(320, 256),
        spp=24,
        views=["paper", "aisle"],
        ggx_alphas=[0.05, 0.1],
        fade_grid=[0.0, 5.0, 15.0, 30.0],
    )


def full_config() -> Config:
    return Config(
        size=(640, 512),
        spp=64,
        views=["paper", "overview", "aisle", "low", "back"],
        ggx_alphas=[0.0, 0.02, 0.05, 0.1],
        fade_grid=[0.0, 2.5, 5.0, 10.0, 20.0, 40.0, 80.0],
    )


class Glossy:
    """Runs the `glossy` binary; every failure is reported with its stderr."""

    def __init__(self, binary: Path, log):
        self.binary = str(binary)
        self.log = log
        self.renders = 0

    def run(self, args: list[str]) -> None:
        cmd = [self.binary, *args]
        env = dict(os.environ)
        env.setdefault("XDG_RUNTIME_DIR", tempfile.gettempdir())
        p = subprocess.run(cmd, capture_output=True, text=True, env=env)
        if p.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed: {p.stderr.strip().splitlines()[-1:]}")

    def modes(self) -> set[str]:
        """Our modes, plus the peers `glossy render --mode` accepts (named in its --help)."""
        p = subprocess.run([self.binary, "render", "--help"], capture_output=True, text=True)
        return set(OUR_MODES) | {m for m in PEER_MODES if m in p.stdout}


def view_flags(view: str, custom: tuple[str, str] | None) -> list[str]:
    if view == "custom" and custom:
        return ["--eye", custom[0], "--target", custom[1]]
    return ["--view", view]


def mode_flags(mode: str, alpha_deg: float, fade_rate: float) -> list[str]:
    """`glossy render` flags of one of our modes (or a peer), floor parameters included."""
    model = ["--alpha-deg", f"{alpha_deg:.6g}", "--fade-rate", f"{fade_rate:.6g}"]
    if mode == "mirror":
        return ["--mode", "mirror"]
    if mode == "glossy-analytic":
        return ["--mode", "glossy", "--attenuation", "analytic", *model]
    if mode.startswith("glossy-"):
        return ["--mode", "glossy", "--attenuation", "planes", "--planes", mode.split("-")[1], *model]
    return ["--mode", mode, *model]


def side_by_side(ours: np.ndarray, ref: np.ndarray, err: np.ndarray) -> np.ndarray:
    gap = np.ones((ours.shape[0], 4, 3), dtype=np.float32)
    return np.concatenate([ours, gap, ref, gap, compare.magma(err)], axis=1)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="scripts/validate",
        description="Measure glossy's reflection modes against Mitsuba 3 references with FLIP.",
    )
    ap.add_argument("--quick", action="store_true", help="320x256, 24 spp, views paper+aisle, GGX 0.05/0.1 (full: 640x512, 64 spp, 5 views, GGX 0/0.02/0.05/0.1)")
    ap.add_argument("--eye", help="x,y,z: validate this custom camera (with --target) besides paper")
    ap.add_argument("--target", help="x,y,z: the point the custom camera looks at")
    ap.add_argument("--out", default="validation-out", help="output folder (report.json, report.md, pictures)")
    ap.add_argument("--glossy", required=True, help="path to the glossy binary")
    ap.add_argument("--cache", default=None, help="reference cache folder (default: OUT/../.validation-cache)")
    ap.add_argument("--spp", type=int, default=None, help="override the reference samples per pixel")
    args = ap.parse_args(argv)

    if (args.eye is None) != (args.target is None):
        print("error: --eye and --target go together", file=sys.stderr)
        return 2
    cfg = quick_config() if args.quick else full_config()
    if args.spp:
        cfg.spp = args.spp
    if args.eye:
        for v in (args.eye, args.target):
            parts = v.split(",")
            try:
                if len(parts) != 3:
                    raise ValueError
                [float(x) for x in parts]
            except ValueError:
                print(f"error: `{v}` is not x,y,z", file=sys.stderr)
                return 2
        cfg.custom = (args.eye, args.target)
        cfg.views = [CALIBRATION_VIEW, "custom"]

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "pictures").mkdir(exist_ok=True)
    cache = Path(args.cache) if args.cache else out.parent / ".validation-cache"
    work = Path(tempfile.mkdtemp(prefix="glossy-validate-"))
    t0 = time.time()

    def log(msg: str) -> None:
        print(f"[{time.time() - t0:6.1f}s] {msg}", file=sys.stderr, flush=True)

    try:
        variant = reference.init_mitsuba()
        log(f"mitsuba {reference.mitsuba_version()} ({variant})")
        glossy = Glossy(Path(args.glossy), log)
        available = glossy.modes()
        modes = [m for m in OUR_MODES + PEER_MODES if m in available]
        missing_peers = [m for m in PEER_MODES if m not in available]
        if missing_peers:
            log(f"peer modes not in `glossy render` yet, skipped: {', '.join(missing_peers)}")
        w, h = cfg.size
        size = f"{w}x{h}"
        common = ["--size", size, "--shading", "unlit", "--floor-texture", "off"]

        exports: dict[str, export.Export] = {}
        masks: dict[str, np.ndarray] = {}
        for v in cfg.views:
            vf = view_flags(v, cfg.custom)
            edir = work / f"export-{v}"
            glossy.run(["export", *vf, *common, "--out-dir", str(edir), "--overwrite"])
            exports[v] = export.load(edir)
            mpath = work / f"mask-{v}.png"
            glossy.run(["render", *vf, *common, "--debug-view", "stencil-mask", "--out", str(mpath)])
            masks[v] = compare.floor_mask(reference.read_png_srgb(mpath))
            log(f"view {v}: exported, floor covers {masks[v].mean():.1%} of the image")

        refs: dict[tuple[str, float], np.ndarray] = {}
        for v in cfg.views:
            for a in cfg.ggx_alphas:
                img, cached = reference.reference(exports[v], a, cfg.spp, cfg.seeds[0], cache)
                refs[(v, a)] = img
                log(f"reference {v} ggx {a}: {'cached' if cached else 'rendered'}")

        # Noise floor: the same reference with another seed.
        a_noise = 0.05 if 0.05 in cfg.ggx_alphas else cfg.ggx_alphas[-1]
        other, cached = reference.reference(exports[CALIBRATION_VIEW], a_noise, cfg.spp, cfg.seeds[1], cache)
        err = compare.flip_map(refs[(CALIBRATION_VIEW, a_noise)], other)
        noise = {
            "view": CALIBRATION_VIEW,
            "ggx_alpha": a_noise,
            "spp": cfg.spp,
            "seeds": list(cfg.seeds),
            "flip_floor": compare.mean_flip(err, masks[CALIBRATION_VIEW]),
            "flip_image": compare.mean_flip(err),
        }
        log(f"noise floor: floor {noise['flip_floor']:.4f}, image {noise['flip_image']:.4f}")

        def ours(v: str, mode: str, alpha_deg: float, fade: float) -> np.ndarray:
            # The mirror ignores the floor parameters: one render per view.
            key = "" if mode == "mirror" else f"-{alpha_deg:.4f}-{fade:.3f}"
            p = work / f"ours-{v}-{mode}{key}.png"
            if not p.exists():
                glossy.run(["render", *view_flags(v, cfg.custom), *common, *mode_flags(mode, alpha_deg, fade), "--out", str(p)])
            return reference.read_png_srgb(p)

        # Calibration on the paper view: best fade rate per GGX alpha for the calibration mode.
        calibration = []
        best: dict[float, float] = {}
        for a in [x for x in cfg.ggx_alphas if x > 0]:
            alpha_deg = mapping.Mapping(1.0, 0.0).params(a)[0]
            scores = []
            for k in cfg.fade_grid:
                e = compare.flip_map(refs[(CALIBRATION_VIEW, a)], ours(CALIBRATION_VIEW, cfg.calibration_mode, alpha_deg, k))
                scores.append((compare.mean_flip(e, masks[CALIBRATION_VIEW]), k))
            score, k_best = min(scores)
            best[a] = k_best
            calibration.append({"ggx_alpha": a, "alpha_deg": alpha_deg,
                                "grid": [{"fade_rate": k, "flip_floor": s} for s, k in scores],
                                "best_fade_rate": k_best})
            log(f"calibration ggx {a}: best fade rate {k_best} (floor FLIP {score:.4f})")
        fitted = mapping.fit(best)
        log(f"mapping: k0 {fitted.k0:.3f}, p {fitted.p:.3f}")

        cases = []
        for v in cfg.views:
            mask = masks[v]
            for a in cfg.ggx_alphas:
                alpha_deg, fade = fitted.params(a)
                for mode in modes:
                    img = ours(v, mode, alpha_deg, fade)
                    e = compare.flip_map(refs[(v, a)], img)
                    pic = f"pictures/{v}-ggx{a:g}-{mode}.png"
                    reference.write_png_srgb(out / pic, side_by_side(img, refs[(v, a)], e))
                    cases.append({
                        "view": v,
                        "held_out": v != CALIBRATION_VIEW,
                        "ggx_alpha": a,
                        "mode": mode,
                        "peer": mode in PEER_MODES,
                        "alpha_deg": alpha_deg if mode != "mirror" else None,
                        "fade_rate": fade if mode != "mirror" else None,
                        "flip_floor": compare.mean_flip(e, mask),
                        "flip_image": compare.mean_flip(e),
                        # Where FLIP is high, is the reflection too dark (fade, Fresnel) or too
                        # bright? Mean linear luminance over the floor, ours and the reference.
                        "floor_luminance": compare.mean_luminance(img, mask),
                        "floor_luminance_reference": compare.mean_luminance(refs[(v, a)], mask),
                        "picture": pic,
                    })
                log(f"view {v} ggx {a}: " + ", ".join(
                    f"{c['mode']} {c['flip_floor']:.3f}" for c in cases if c["view"] == v and c["ggx_alpha"] == a))

        targets = evaluate_targets(cases, noise)
        report = {
            "config": {"size": [w, h], "spp": cfg.spp, "views": cfg.views, "ggx_alphas": cfg.ggx_alphas,
                       "fade_grid": cfg.fade_grid, "quick": bool(args.quick), "custom": cfg.custom,
                       "mitsuba": reference.mitsuba_version(), "variant": variant,
                       "calibration_view": CALIBRATION_VIEW, "calibration_mode": cfg.calibration_mode,
                       "modes": modes, "peers_missing": missing_peers},
            "noise_floor": noise,
            "mapping": fitted.to_json(),
            "calibration": calibration,
            "cases": cases,
            "targets": targets,
            "seconds": time.time() - t0,
        }
        tmp = out / ".report.json.partial"
        tmp.write_text(json.dumps(report, indent=2) + "\n")
        os.replace(tmp, out / "report.json")
        tmp = out / ".report.md.partial"
        tmp.write_text(markdown(report))
        os.replace(tmp, out / "report.md")
        log(f"wrote {out / 'report.json'}, {out / 'report.md'} and {len(cases)} pictures")
        return 0
    except (RuntimeError, export.ExportError, ValueError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    finally:
        shutil.rmtree(work, ignore_errors=True)


def evaluate_targets(cases: list[dict], noise: dict) -> dict:
    """The issue's two targets, per view and GGX alpha, with the numbers they compare."""
    by = {}
    for c in cases:
        by.setdefault((c["view"], c["ggx_alpha"]), {})[c["mode"]] = c["flip_floor"]
    t1, t2 = [], []
    for (v, a), m in sorted(by.items()):
        if a in (0.05, 0.1) and "glossy-128" in m and "mirror" in m:
            ratio = m["glossy-128"] / m["mirror"] if m["mirror"] > 0 else float("inf")
            t1.append({"view": v, "ggx_alpha": a, "glossy128": m["glossy-128"], "mirror": m["mirror"],
                       "ratio": ratio, "met": ratio <= 0.6})
        ours = {k: x for k, x in m.items() if k in OUR_MODES}
        peers = {k: x for k, x in m.items() if k in PEER_MODES}
        best_mode = min(ours, key=ours.get)
        limit = noise["flip_floor"] + 0.03
        t2.append({"view": v, "ggx_alpha": a, "best_mode": best_mode, "best": ours[best_mode],
                   "limit": limit, "within_noise": ours[best_mode] <= limit,
                   "best_peer": min(peers.values()) if peers else None,
                   "beats_peers": all(ours[best_mode] < x for x in peers.values()) if peers else None})
    return {
        "glossy128_vs_mirror": {"rule": "floor FLIP of glossy-128 <= 0.6 x mirror's, GGX 0.05 and 0.1, every view",
                                "rows": t1, "met": bool(t1) and all(r["met"] for r in t1)},
        "best_vs_noise_and_peers": {"rule": "best of ours <= noise floor + 0.03 on the floor, and below every peer",
                                    "rows": t2,
                                    "met": bool(t2) and all(r["within_noise"] and r["beats_peers"] is not False for r in t2)},
    }


def markdown(r: dict) -> str:
    c = r["config"]
    n = r["noise_floor"]
    lines = [
        "# glossy against Mitsuba 3: FLIP report",
        "",
        f"{c['size'][0]}x{c['size'][1]}, {c['spp']} spp, Mitsuba {c['mitsuba']} ({c['variant']}), "
        f"{'quick' if c['quick'] else 'full'} run, {r['seconds']:.0f} s. Calibration on `{c['calibration_view']}` "
        f"with {c['calibration_mode']}; other views are held out.",
        "",
        f"Noise floor (two seeds, `{n['view']}`, GGX {n['ggx_alpha']}): floor {n['flip_floor']:.4f}, "
        f"image {n['flip_image']:.4f}.",
        "",
        f"Mapping: `{r['mapping']['formula']}` with k0 = {r['mapping']['k0']:.3f}, p = {r['mapping']['p']:.3f}.",
        "",
    ]
    if c["peers_missing"]:
        lines += [f"Peer modes not available in `glossy render`: {', '.join(c['peers_missing'])}.", ""]
    modes = c["modes"]
    lines += ["## Floor FLIP (lower is better)", "",
              "| view | GGX alpha | " + " | ".join(modes) + " |",
              "|---|---:|" + "---:|" * len(modes)]
    by = {}
    for x in r["cases"]:
        by.setdefault((x["view"], x["ggx_alpha"]), {})[x["mode"]] = x
    for (v, a), m in by.items():
        tag = v + ("" if v == c["calibration_view"] else " (held out)")
        lines.append(f"| {tag} | {a:g} | " + " | ".join(f"{m[k]['flip_floor']:.4f}" if k in m else "-" for k in modes) + " |")
    lines += ["", "## Whole-image FLIP", "",
              "| view | GGX alpha | " + " | ".join(modes) + " |",
              "|---|---:|" + "---:|" * len(modes)]
    for (v, a), m in by.items():
        lines.append(f"| {v} | {a:g} | " + " | ".join(f"{m[k]['flip_image']:.4f}" if k in m else "-" for k in modes) + " |")
    t = r["targets"]
    lines += ["", "## Floor brightness, ours / reference (mean linear luminance over the floor)", "",
              "| view | GGX alpha | " + " | ".join(modes) + " |",
              "|---|---:|" + "---:|" * len(modes)]
    for (v, a), m in by.items():
        lines.append(f"| {v} | {a:g} | " + " | ".join(
            f"{m[k]['floor_luminance'] / max(m[k]['floor_luminance_reference'], 1e-9):.2f}" if k in m else "-"
            for k in modes) + " |")
    lines += ["", "## Targets", "", f"**{t['glossy128_vs_mirror']['rule']}**: "
              f"{'met' if t['glossy128_vs_mirror']['met'] else 'NOT met'}", "",
              "| view | GGX alpha | glossy-128 | mirror | ratio |", "|---|---:|---:|---:|---:|"]
    for row in t["glossy128_vs_mirror"]["rows"]:
        lines.append(f"| {row['view']} | {row['ggx_alpha']:g} | {row['glossy128']:.4f} | {row['mirror']:.4f} | "
                     f"{row['ratio']:.2f}{'' if row['met'] else ' (missed)'} |")
    lines += ["", f"**{t['best_vs_noise_and_peers']['rule']}**: "
              f"{'met' if t['best_vs_noise_and_peers']['met'] else 'NOT met'}", "",
              "| view | GGX alpha | best of ours | floor FLIP | noise + 0.03 | best peer |", "|---|---:|---|---:|---:|---:|"]
    for row in t["best_vs_noise_and_peers"]["rows"]:
        peer = "-" if row["best_peer"] is None else f"{row['best_peer']:.4f}"
        lines.append(f"| {row['view']} | {row['ggx_alpha']:g} | {row['best_mode']} | {row['best']:.4f} | "
                     f"{row['limit']:.4f} | {peer} |")
    lines += ["", "## Calibration (`paper`)", "", "| GGX alpha | alpha_deg | " +
              " | ".join(f"k={g['fade_rate']:g}" for g in r["calibration"][0]["grid"]) + " | best k |" if r["calibration"] else "",
              "|---:|---:|" + "---:|" * (len(r["calibration"][0]["grid"]) + 1) if r["calibration"] else ""]
    for cal in r["calibration"]:
        lines.append(f"| {cal['ggx_alpha']:g} | {cal['alpha_deg']:.2f} | " +
                     " | ".join(f"{g['flip_floor']:.4f}" for g in cal["grid"]) + f" | {cal['best_fade_rate']:g} |")
    lines += ["", "Pictures (ours | Mitsuba | FLIP) are in `pictures/`.", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
