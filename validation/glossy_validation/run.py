"""`scripts/validate`: export each view, path-trace references, render every mode, compare with
FLIP, calibrate the paper model and the peers on the `paper` view, and write report.json,
report.md, pictures and (full run) the Pareto plot of floor FLIP against frame time.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import Future, ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
import multiprocessing

import numpy as np

from . import calibration, cli, compare, contact, export, mapping, modes, pareto, reference
from .modes import GGX, MIRROR, MIRROR_FRESNEL, PAPER_MODES, PEER_MODES

CALIBRATION_VIEW = "paper"
#: The modes `best_vs_noise_and_peers` counts as ours.
OUR_MODES = [GGX, MIRROR, *PAPER_MODES]
#: GGX alphas whose cases the Pareto plot averages.
PARETO_ALPHAS = [0.05, 0.1]
BENCH_SIZE = "1280x1024"
#: Ratios of ours over the reference's floor luminance that the energy target allows.
ENERGY_TOLERANCE = 0.05


@dataclass
class Config:
    """What one run measures."""

    size: tuple[int, int]
    spp: int
    views: list[str]
    ggx_alphas: list[float]
    fade_grid: list[float]
    peer_alpha_deg_grid: list[float]
    peer_fresnel_off_grid: list[float]
    calibration_mode: str = "glossy-128"
    seeds: tuple[int, int] = (1, 2)
    extra: dict = field(default_factory=dict)


def quick_config() -> Config:
    # 300x240 (the full run's and the bench's 1.25 aspect) rather than 320x256: on Mesa 22.3's
    # lavapipe a frame 256 rows high takes ~27 s against ~0.4 s for 255 or 257 rows (any mode).
    return Config(
        size=(300, 240),
        spp=24,
        views=["paper", "aisle"],
        ggx_alphas=[0.0, 0.05, 0.2],
        fade_grid=[0.0, 5.0, 15.0, 30.0],
        peer_alpha_deg_grid=[0.0, 2.0, 5.0, 10.0, 20.0],
        peer_fresnel_off_grid=[0.0, 10.0],
    )


def full_config() -> Config:
    return Config(
        size=(640, 512),
        spp=64,
        views=["paper", "overview", "aisle", "low", "back"],
        ggx_alphas=[0.0, 0.02, 0.05, 0.1, 0.2, 0.3],
        fade_grid=[0.0, 2.5, 5.0, 10.0, 20.0, 40.0, 80.0],
        peer_alpha_deg_grid=[0.0, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0],
        peer_fresnel_off_grid=[0.0, 4.0, 16.0],
    )


@dataclass(frozen=True)
class View:
    """One camera on one scene. `name` is the report's `view`."""

    name: str
    scene: str = "cathedral"
    view: str | None = None
    eye: str | None = None
    target: str | None = None

    def flags(self) -> list[str]:
        f = [] if self.scene == "cathedral" else ["--scene", self.scene]
        if self.eye is not None:
            return [*f, "--eye", self.eye, "--target", self.target]
        return [*f, "--view", self.view or self.name]

    @property
    def file_part(self) -> str:
        return re.sub(r"[^A-Za-z0-9._-]+", "-", self.name)


def views_of(args: cli.Args, cfg: Config) -> list[View]:
    """The run's views; the first is always the cathedral's `paper` (calibration)."""
    if args.scene is not None:
        stem = args.scene.stem
        vs = [View(CALIBRATION_VIEW), View(f"{stem}:default", str(args.scene), "default")]
        if args.eye:
            vs.append(View(f"{stem}:custom", str(args.scene), None, args.eye, args.target))
        return vs
    if args.eye:
        return [View(CALIBRATION_VIEW), View("custom", eye=args.eye, target=args.target)]
    return [View(v) for v in cfg.views]


def _floor_flip_job(job) -> float:
    ref, img, mask = job
    return compare.floor_flip(ref, img, mask)


def _flip_map_job(job) -> np.ndarray:
    ref, img = job
    return compare.flip_map(ref, img)


class FlipPool:
    """FLIP in `jobs` worker processes (spawned: Mitsuba's JIT threads in this process must not
    be forked); jobs = 1 computes in this process."""

    def __init__(self, jobs: int):
        self.jobs = max(1, int(jobs))
        self.pool = None
        if self.jobs > 1:
            self.pool = ProcessPoolExecutor(max_workers=self.jobs, mp_context=multiprocessing.get_context("spawn"))

    def floor_flips(self, jobs: list) -> list[float]:
        if self.pool is None or len(jobs) < 2:
            return [_floor_flip_job(j) for j in jobs]
        return list(self.pool.map(_floor_flip_job, jobs))

    def flip_maps(self, jobs: list) -> list[np.ndarray]:
        if self.pool is None or len(jobs) < 2:
            return [_flip_map_job(j) for j in jobs]
        return list(self.pool.map(_flip_map_job, jobs))

    def shutdown(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(cancel_futures=True)


class Glossy:
    """Runs the `glossy` binary; every failure is reported with its stderr."""

    def __init__(self, binary: Path):
        self.binary = str(binary)
        self.renders = 0
        self.render_s = 0.0

    def run(self, args: list[str]) -> str:
        cmd = [self.binary, *args]
        env = dict(os.environ)
        env.setdefault("XDG_RUNTIME_DIR", tempfile.gettempdir())
        t = time.time()
        p = subprocess.run(cmd, capture_output=True, text=True, env=env)
        self.render_s += time.time() - t
        self.renders += 1
        if p.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed: {p.stderr.strip().splitlines()[-3:]}")
        return p.stdout


def side_by_side(ours: np.ndarray, ref: np.ndarray, err: np.ndarray) -> np.ndarray:
    gap = np.ones((ours.shape[0], 4, 3), dtype=np.float32)
    return np.concatenate([ours, gap, ref, gap, compare.magma(err)], axis=1)


def main(argv: list[str] | None = None) -> int:
    args = cli.parse(sys.argv[1:] if argv is None else argv)
    cfg = quick_config() if args.quick else full_config()
    if args.spp:
        cfg.spp = args.spp
    do_pareto = (not args.quick) if args.pareto is None else args.pareto
    views = views_of(args, cfg)

    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    (out / "pictures").mkdir(exist_ok=True)
    cache = args.cache if args.cache else out.parent / ".validation-cache"
    work = Path(tempfile.mkdtemp(prefix="glossy-validate-"))
    t0 = time.time()

    def log(msg: str) -> None:
        print(f"[{time.time() - t0:6.1f}s] {msg}", file=sys.stderr, flush=True)

    try:
        variant = reference.init_mitsuba()
        log(f"mitsuba {reference.mitsuba_version()} ({variant})")
        glossy = Glossy(args.glossy)
        caps = modes.Capabilities.probe(glossy.binary)
        run_modes = [m for m in modes.ALL_MODES if m in caps.modes]
        missing = [m for m in modes.ALL_MODES if m not in caps.modes]
        if missing:
            log(f"modes not in this `glossy render`, skipped: {', '.join(missing)}")
        w, h = cfg.size
        common = ["--size", f"{w}x{h}", "--shading", "unlit", "--floor-texture", "off"]
        if args.environment is not None:
            common += ["--environment", args.environment]
        if args.environment_rotation_deg is not None:
            common += ["--environment-rotation-deg", f"{args.environment_rotation_deg:g}"]

        exports: dict[str, export.Export] = {}
        masks: dict[str, np.ndarray] = {}
        bands: dict[str, np.ndarray] = {}
        iors: dict[str, float] = {}
        for v in views:
            edir = work / f"export-{v.file_part}"
            glossy.run(["export", *v.flags(), *common, "--out-dir", str(edir), "--overwrite"])
            exports[v.name] = export.load(edir)
            floor = exports[v.name].floor
            iors[v.name] = float(floor["material"].get("ior", 1.5)) if floor else 1.5
            mpath = work / f"mask-{v.file_part}.png"
            glossy.run(["render", *v.flags(), *common, "--debug-view", "stencil-mask", "--out", str(mpath)])
            masks[v.name] = compare.floor_mask(reference.read_png_srgb(mpath))
            if not masks[v.name].any():
                raise ValueError(f"view {v.name}: the floor is not in view (empty stencil mask)")
            log(f"view {v.name}: exported, floor covers {masks[v.name].mean():.1%} of the image")
            bands[v.name] = contact.band_mask(contact.contact_pixels(exports[v.name], masks[v.name].shape),
                                              masks[v.name], contact.band_px(h))
            band_picture = np.zeros((h, w, 3), dtype=np.float32)
            band_picture[masks[v.name]] = 0.25
            band_picture[bands[v.name]] = 1.0
            reference.write_png_srgb(out / f"pictures/{v.file_part}-contact-band.png", band_picture)
            log(f"view {v.name}: contact band of {int(bands[v.name].sum())} floor pixels "
                f"({contact.band_px(h)} px beside and above the contact lines)")

        # References: first those nobody else is rendering (another run may share the cache),
        # then wait for the rest.
        a_noise = 0.05 if 0.05 in cfg.ggx_alphas else cfg.ggx_alphas[-1]
        wanted = [(v.name, a, cfg.seeds[0]) for v in views for a in cfg.ggx_alphas]
        # A second seed of each view at a_noise: the calibration view's gives the noise floor the
        # targets use; the others' tell how noisy each held-out view's reference is (a bright
        # map makes an open scene's far noisier than the cathedral's), reported beside it.
        second = [(v.name, a_noise, cfg.seeds[1]) for v in views]
        wanted += second
        got: dict[tuple[str, float, int], np.ndarray] = {}
        for wait in (False, True):
            for key in wanted:
                if key in got:
                    continue
                vname, a, seed = key
                img, cached = reference.reference(exports[vname], a, cfg.spp, seed, cache, wait=wait)
                if img is not None:
                    got[key] = img
                    log(f"reference {vname} ggx {a:g} seed {seed}: {'cached' if cached else 'rendered'}")
        refs = {(v.name, a): got[(v.name, a, cfg.seeds[0])] for v in views for a in cfg.ggx_alphas}
        other = got[(CALIBRATION_VIEW, a_noise, cfg.seeds[1])]
        noise_by_view = {
            vname: compare.mean_flip(compare.flip_map(refs[(vname, a)], got[(vname, a, seed)]), masks[vname])
            for vname, a, seed in second
        }

        # Noise floor: the same reference with another seed.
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
        noise["flip_floor_by_view"] = noise_by_view
        # The contact band's own noise: one seed's band light over the other's.
        noise["contact_band_ratio_by_view"] = {
            vname: contact.band_ratio(got[(vname, a, seed)], refs[(vname, a)], bands[vname])
            for vname, a, seed in second
        }
        for vname, flip in noise_by_view.items():
            band = noise["contact_band_ratio_by_view"][vname]
            log(f"reference noise, view {vname} (GGX {a_noise:g}, two seeds): floor {flip:.4f}, "
                f"contact band {'-' if band is None else format(band, '.3f')}")
        if args.references_only:
            log(f"references are in {cache}")
            return 0

        by_name = {v.name: v for v in views}

        # Our renders run one at a time in a background thread, ahead of the FLIP computations
        # that need them (`prefetch`); FLIP runs in a pool of worker processes.
        render_pool = ThreadPoolExecutor(max_workers=args.render_jobs)
        # Our renders are kept beside the reference cache, keyed by the binary (path, size and
        # modification time) and the render size, so a rerun with the same binary reuses them.
        st = os.stat(glossy.binary)
        bin_key = hashlib.sha256(f"{os.path.realpath(glossy.binary)}|{st.st_size}|{st.st_mtime_ns}".encode()).hexdigest()[:16]
        renders_dir = cache / f"renders-{bin_key}-{w}x{h}"
        renders_dir.mkdir(parents=True, exist_ok=True)
        pending: dict[Path, Future] = {}
        flips = FlipPool(args.jobs)

        def ours_path(vname: str, mode: str, params: dict) -> Path:
            key = hashlib.sha256(json.dumps([by_name[vname].flags(), common, modes.flags(mode, params, caps)]).encode()).hexdigest()[:12]
            return renders_dir / f"{by_name[vname].file_part}-{mode}-{modes.params_key(params)}-{key}.png"

        def render(vname: str, mode: str, params: dict, p: Path) -> None:
            glossy.run(["render", *by_name[vname].flags(), *common, *modes.flags(mode, params, caps),
                        "--out", str(p)])

        def prefetch(items) -> None:
            for vname, mode, params in items:
                p = ours_path(vname, mode, params)
                if not p.exists() and p not in pending:
                    pending[p] = render_pool.submit(render, vname, mode, params, p)

        def ours(vname: str, mode: str, params: dict) -> np.ndarray:
            p = ours_path(vname, mode, params)
            if p in pending:
                pending.pop(p).result()
            elif not p.exists():
                render(vname, mode, params, p)
            return reference.read_png_srgb(p)

        def floor_flips(jobs: list[tuple[str, float, np.ndarray]]) -> list[float]:
            """Floor FLIP of each (view, GGX alpha, our image), in parallel."""
            return flips.floor_flips([(refs[(v, a)], img, masks[v]) for v, a, img in jobs])

        def floor_flip(vname: str, a: float, img: np.ndarray) -> float:
            return floor_flips([(vname, a, img)])[0]

        # The paper model's calibration on the paper view (unchanged): the best fade rate per GGX
        # alpha for glossy-128, then mapping.fit.
        calib_alphas = [x for x in cfg.ggx_alphas if x > 0]
        paper_calibration, best_fade = [], {}
        if cfg.calibration_mode in run_modes and calib_alphas:
            grid_params = {a: [{"alpha_deg": mapping.Mapping(1.0, 0.0).params(a)[0], "fade_rate": k}
                               for k in cfg.fade_grid] for a in calib_alphas}
            prefetch([(CALIBRATION_VIEW, cfg.calibration_mode, q) for a in calib_alphas for q in grid_params[a]])
            for a in calib_alphas:
                alpha_deg = grid_params[a][0]["alpha_deg"]
                fl = floor_flips([(CALIBRATION_VIEW, a, ours(CALIBRATION_VIEW, cfg.calibration_mode, q))
                                  for q in grid_params[a]])
                scores = list(zip(fl, cfg.fade_grid))
                score, k_best = min(scores)
                best_fade[a] = k_best
                paper_calibration.append({"ggx_alpha": a, "alpha_deg": alpha_deg,
                                          "grid": [{"fade_rate": k, "flip_floor": s} for s, k in scores],
                                          "best_fade_rate": k_best})
                log(f"calibration paper model ggx {a:g}: best fade rate {k_best:g} (floor FLIP {score:.4f})")
        fitted = mapping.fit(best_fade) if best_fade else mapping.Mapping(0.0, 0.0)
        log(f"mapping: k0 {fitted.k0:.3f}, p {fitted.p:.3f}")

        # The peers' calibration on the paper view: blur size x Fresnel per GGX alpha.
        peer_tables: dict[str, calibration.PeerTable] = {}
        peer_calibration = []
        run_peers = [m for m in PEER_MODES if m in run_modes]
        peer_grid = [(d, True) for d in cfg.peer_alpha_deg_grid] + [(d, False) for d in cfg.peer_fresnel_off_grid]
        prefetch([(CALIBRATION_VIEW, peer, {"alpha_deg": d, "fresnel": fr}) for peer in run_peers for d, fr in peer_grid])
        for peer in run_peers:
            imgs = {(d, fr): ours(CALIBRATION_VIEW, peer, {"alpha_deg": d, "fresnel": fr}) for d, fr in peer_grid}
            keys = list(imgs)
            fl = floor_flips([(CALIBRATION_VIEW, a, imgs[k]) for a in cfg.ggx_alphas for k in keys])
            best = {}
            for ai, a in enumerate(cfg.ggx_alphas):
                grid = [calibration.GridPoint(d, fr, fl[ai * len(keys) + j]) for j, (d, fr) in enumerate(keys)]
                win = calibration.select(grid)
                best[a] = win
                peer_calibration.append({
                    "peer": peer, "ggx_alpha": a,
                    "grid": [{"alpha_deg": g.alpha_deg, "fresnel": g.fresnel, "flip_floor": g.flip_floor} for g in grid],
                    "best_alpha_deg": win.alpha_deg, "best_fresnel": win.fresnel, "best_flip_floor": win.flip_floor,
                })
                log(f"calibration {peer} ggx {a:g}: alpha_deg {win.alpha_deg:g}, fresnel "
                    f"{'on' if win.fresnel else 'off'} (floor FLIP {win.flip_floor:.4f})")
            peer_tables[peer] = calibration.PeerTable(peer, best)
        peer_fits = {p: calibration.fit_tan({a: g.alpha_deg for a, g in t.best.items()}) for p, t in peer_tables.items()}

        def params_for(mode: str, vname: str, a: float) -> dict:
            if mode == GGX:
                return {"roughness": a, "ior": iors[vname]}
            if mode == MIRROR_FRESNEL:
                return {"ior": iors[vname]}
            if mode == MIRROR:
                return {}
            if mode in PAPER_MODES:
                d, k = fitted.params(a)
                return {"alpha_deg": d, "fade_rate": k}
            return peer_tables[mode].params(a)

        cases = []
        prefetch([(v.name, mode, params_for(mode, v.name, a)) for v in views for a in cfg.ggx_alphas for mode in run_modes])
        for v in views:
            mask = masks[v.name]
            for a in cfg.ggx_alphas:
                ref = refs[(v.name, a)]
                imgs = {mode: ours(v.name, mode, params_for(mode, v.name, a)) for mode in run_modes}
                errs = dict(zip(run_modes, flips.flip_maps([(ref, imgs[m]) for m in run_modes])))
                for mode in run_modes:
                    params = params_for(mode, v.name, a)
                    img = imgs[mode]
                    e = errs[mode]
                    pic = f"pictures/{v.file_part}-ggx{a:g}-{mode}.png"
                    reference.write_png_srgb(out / pic, side_by_side(img, ref, e))
                    cases.append({
                        "view": v.name,
                        "scene": v.scene,
                        "held_out": v.name != CALIBRATION_VIEW,
                        "ggx_alpha": a,
                        "mode": mode,
                        "peer": mode in PEER_MODES,
                        "params": params,
                        "flags": modes.flags(mode, params, caps),
                        "alpha_deg": params.get("alpha_deg"),
                        "fade_rate": params.get("fade_rate"),
                        "flip_floor": compare.mean_flip(e, mask),
                        "flip_image": compare.mean_flip(e),
                        # Where FLIP is high, is the reflection too dark or too bright? Mean linear
                        # luminance over the floor, ours and the reference, also per third of rows.
                        "floor_luminance": compare.mean_luminance(img, mask),
                        "floor_luminance_reference": compare.mean_luminance(ref, mask),
                        "floor_luminance_ratio": compare.luminance_ratio(img, ref, mask),
                        "floor_luminance_ratio_thirds": compare.luminance_ratio_thirds(img, ref, mask),
                        # The reflected light beside and above the contact lines (contact.py).
                        "contact_band_ratio": contact.band_ratio(img, ref, bands[v.name]),
                        "picture": pic,
                    })
                log(f"view {v.name} ggx {a:g}: " + ", ".join(
                    f"{c['mode']} {c['flip_floor']:.3f}" for c in cases if c["view"] == v.name and c["ggx_alpha"] == a))

        targets = evaluate_targets(cases, noise)
        pareto_section = None
        report = {
            "config": {"size": [w, h], "spp": cfg.spp, "views": [v.name for v in views],
                       "scenes": sorted({v.scene for v in views}),
                       "ggx_alphas": cfg.ggx_alphas, "fade_grid": cfg.fade_grid,
                       "peer_alpha_deg_grid": cfg.peer_alpha_deg_grid,
                       "peer_fresnel_off_grid": cfg.peer_fresnel_off_grid, "quick": bool(args.quick),
                       "custom": [args.eye, args.target] if args.eye else None,
                       "mitsuba": reference.mitsuba_version(), "variant": variant,
                       "calibration_view": CALIBRATION_VIEW, "calibration_mode": cfg.calibration_mode,
                       "modes": run_modes, "modes_missing": missing,
                       "peers_missing": [m for m in PEER_MODES if m in missing],
                       "glossy_has_model_flag": caps.has_model,
                       "contact_band": {"px": contact.band_px(h), "cut_height_eye_heights": contact.CONTACT_HEIGHT,
                                        "pixels": {v.name: int(bands[v.name].sum()) for v in views}}},
            "noise_floor": noise,
            "mapping": fitted.to_json(),
            "calibration": paper_calibration,
            "peer_calibration": {
                "rule": "per GGX alpha, the (alpha_deg, fresnel) of the grid with the lowest floor FLIP on `paper` "
                        "(ties: smaller blur, then Fresnel on); held-out views use the table as it is",
                "tables": {p: [{"ggx_alpha": a, "alpha_deg": g.alpha_deg, "fresnel": g.fresnel,
                                "flip_floor_paper": g.flip_floor} for a, g in sorted(t.best.items())]
                           for p, t in peer_tables.items()},
                "fits": peer_fits,
                "grids": peer_calibration,
            },
            "cases": cases,
            "targets": targets,
            "pareto": pareto_section,
            "renders": glossy.renders,
            "seconds": time.time() - t0,
        }
        write_atomic(out / "report.json", json.dumps(report, indent=2) + "\n")
        write_atomic(out / "report.md", markdown(report))
        if do_pareto:
            log(f"wrote {out / 'report.json'}; the Pareto plot's renders and bench runs follow")
            try:
                report["pareto"] = run_pareto(glossy, caps, cases, views, cfg, params_for, ours, prefetch,
                                              floor_flips, args.bench_frames, out, work, log)
            except (RuntimeError, ValueError, OSError, KeyError) as e:
                report["pareto"] = {"error": str(e)}
                log(f"pareto failed: {e}")
            report["renders"] = glossy.renders
            report["seconds"] = time.time() - t0
            write_atomic(out / "report.json", json.dumps(report, indent=2) + "\n")
            write_atomic(out / "report.md", markdown(report))
            if "error" in report["pareto"]:
                return 1
        log(f"wrote {out / 'report.json'}, {out / 'report.md'} and {len(cases)} pictures "
            f"({glossy.renders} glossy runs, {glossy.render_s:.0f} s of them)")
        return 0
    except (RuntimeError, export.ExportError, ValueError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    finally:
        for pool in ("render_pool", "flips"):
            obj = locals().get(pool)
            if obj is not None:
                obj.shutdown(cancel_futures=True) if pool == "render_pool" else obj.shutdown()
        shutil.rmtree(work, ignore_errors=True)


def write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.partial")
    tmp.write_text(text)
    os.replace(tmp, path)


def pareto_configs(caps: modes.Capabilities, ggx_scales: bool) -> list[dict]:
    """The configurations of the Pareto plot: every mode at its default quality, plus the
    reflection buffer scales of ggx where it follows `--reflection-scale` (the paper's modes keep
    the paper's quarter resolution)."""
    cs = []
    for m in modes.ALL_MODES:
        if m in caps.modes and m in caps.bench_modes:
            cs.append({"label": m, "mode": m, "extra": {}, "settings": "calibrated" if m in PEER_MODES else "default"})
    if GGX in caps.modes and GGX in caps.bench_modes and ggx_scales:
        for s in (1.0, 0.5):  # its default at GGX 0.05 and 0.1 is 0.25
            cs.append({"label": f"ggx scale {s:g}", "mode": GGX, "extra": {"reflection_scale": s},
                       "settings": f"--reflection-scale {s:g}"})
    return cs


def run_pareto(glossy, caps, cases, views, cfg, params_for, ours, prefetch, floor_flips, frames, out, work,
               log) -> dict | None:
    alphas = [a for a in PARETO_ALPHAS if a in cfg.ggx_alphas]
    if not alphas:
        log("pareto: no case at GGX 0.05 or 0.1, skipped")
        return None
    # Does ggx follow --reflection-scale? Only then are its scales settings of their own.
    ggx_scales = False
    if GGX in caps.modes and caps.has_reflection_scale:
        p = params_for(GGX, CALIBRATION_VIEW, alphas[0])
        prefetch([(CALIBRATION_VIEW, GGX, {**p, "reflection_scale": x}) for x in (1.0, 0.25)])
        ggx_scales = not np.array_equal(ours(CALIBRATION_VIEW, GGX, {**p, "reflection_scale": 1.0}),
                                        ours(CALIBRATION_VIEW, GGX, {**p, "reflection_scale": 0.25}))
        log(f"pareto: ggx {'follows' if ggx_scales else 'ignores'} --reflection-scale")
    configs = pareto_configs(caps, ggx_scales)
    if not configs:
        log("pareto: `glossy bench` knows none of the modes, skipped")
        return None
    base = {(c["view"], c["ggx_alpha"], c["mode"]): c["flip_floor"] for c in cases}
    # FLIP of each configuration over every view at the Pareto alphas.
    todo = [(c, v.name, a) for c in configs if c["extra"] for v in views for a in alphas]
    prefetch([(v, c["mode"], {**params_for(c["mode"], v, a), **c["extra"]}) for c, v, a in todo])
    extra = floor_flips([(v, a, ours(v, c["mode"], {**params_for(c["mode"], v, a), **c["extra"]})) for c, v, a in todo])
    extra_by = {(id(c), v, a): f for (c, v, a), f in zip(todo, extra)}
    for c in configs:
        fl = [extra_by[(id(c), v.name, a)] if c["extra"] else base[(v.name, a, c["mode"])] for v in views for a in alphas]
        c["flip_floor"] = float(np.mean(fl))
        c["cases"] = len(fl)
    # Frame time: one bench run per distinct flag set and alpha, each with the mirror, so each
    # mode's ratio to the mirror of its own run is known.
    groups = []
    for a in alphas:
        # A mode appears once per bench run: configurations of the same mode (ggx at several
        # scales) go to different runs.
        items = [(c["mode"], c, modes.bench_flags(c["mode"], {**params_for(c["mode"], CALIBRATION_VIEW, a), **c["extra"]}, caps))
                 for c in configs]
        for fl, cs in modes.merge_bench_groups(items):
            groups.append((a, [x for k, v in fl.items() for x in (k, v)], cs))
    bench_runs = []
    adapter = "?"
    clock: list[str] = []  # [] = bench's default (GPU timestamps where the adapter has them)
    for a, fl, cs in groups:
        names = list(dict.fromkeys([MIRROR, *[c["mode"] for c in cs]]))
        jpath = work / f"bench-{len(bench_runs)}.json"
        cmd = ["bench", "--size", BENCH_SIZE, "--frames", str(frames), "--warmup", "2",
               "--modes", ",".join(names), *fl, "--json", str(jpath)]
        try:
            glossy.run(cmd + clock)
        except RuntimeError as e:
            if clock or bench_runs:
                raise
            # One clock for every run: where the GPU clock fails, time all of them on the CPU.
            log(f"bench failed on its default clock, every bench run uses --clock cpu: {e}")
            clock = ["--clock", "cpu"]
            glossy.run(cmd + clock)
        rep = json.loads(jpath.read_text())
        adapter = rep.get("adapter", adapter)
        ms = {m["name"]: m for m in rep["modes"]}
        bench_runs.append({"ggx_alpha": a, "flags": list(fl), "modes": names, "clock": rep.get("clock"),
                           "frame_ms_median": {k: v["frame_ms_median"] for k, v in ms.items()}})
        for c in cs:
            c.setdefault("bench", []).append({"run": len(bench_runs) - 1, "ggx_alpha": a,
                                              "frame_ms": ms[c["mode"]]["frame_ms_median"],
                                              "mirror_ms": ms[MIRROR]["frame_ms_median"]})
        log(f"bench ggx {a:g} {' '.join(fl)}: " + ", ".join(f"{k} {v['frame_ms_median']:.1f} ms" for k, v in ms.items()))
    m = pareto.mirror_median([c["bench"] for c in configs])
    points = [pareto.from_bench(c["label"], c["mode"], c["settings"], c["flip_floor"], c["cases"], c["bench"], m)
              for c in configs]
    fr = pareto.front(points)
    clock_name = bench_runs[0]["clock"] if bench_runs else None
    section = {"alphas": alphas, "bench_size": BENCH_SIZE, "adapter": adapter, "clock": clock_name}
    pareto.plot(points, out / "pareto.png", pareto.title_of(section, {"views": [v.name for v in views], "size": cfg.size}))
    (out / "pareto.csv").write_text(pareto.to_csv(points))
    (out / "pareto.md").write_text(pareto.to_markdown(points, alphas, BENCH_SIZE, adapter, clock_name))
    log("pareto front: " + ", ".join(p.label for p in fr))
    return {"alphas": alphas, "bench_size": BENCH_SIZE, "frames": frames, "warmup": 2, "adapter": adapter,
            "clock": bench_runs[0]["clock"] if bench_runs else None,
            "points": [{k: getattr(p, k) for k in pareto.COLUMNS} | {"bench": p.bench} for p in points],
            "front": [p.label for p in fr], "bench_runs": bench_runs,
            "files": ["pareto.png", "pareto.csv", "pareto.md"]}


def _rows_by_case(cases: list[dict]) -> dict:
    by: dict = {}
    for c in cases:
        by.setdefault((c["view"], c["ggx_alpha"]), {})[c["mode"]] = c
    return by


def evaluate_targets(cases: list[dict], noise: dict) -> dict:
    """The targets, per view and GGX alpha, with the numbers they compare."""
    by = _rows_by_case(cases)
    limit = noise["flip_floor"] + 0.03
    t1, t2, fid, vs_peers, energy = [], [], [], [], []
    for (v, a), m in by.items():  # the run's order: views, then alphas
        f = {k: x["flip_floor"] for k, x in m.items()}
        if a in (0.05, 0.1) and "glossy-128" in f and MIRROR in f:
            ratio = f["glossy-128"] / f[MIRROR] if f[MIRROR] > 0 else float("inf")
            t1.append({"view": v, "ggx_alpha": a, "glossy128": f["glossy-128"], "mirror": f[MIRROR],
                       "ratio": ratio, "met": ratio <= 0.6})
        ours = {k: x for k, x in f.items() if k in OUR_MODES}
        peers = {k: x for k, x in f.items() if k in PEER_MODES}
        if ours:
            best_mode = min(ours, key=ours.get)
            t2.append({"view": v, "ggx_alpha": a, "best_mode": best_mode, "best": ours[best_mode],
                       "limit": limit, "within_noise": ours[best_mode] <= limit,
                       "best_peer": min(peers.values()) if peers else None,
                       "beats_peers": all(ours[best_mode] < x for x in peers.values()) if peers else None})
        if GGX in f:
            fid.append({"view": v, "ggx_alpha": a, "ggx": f[GGX], "limit": limit,
                        "excess": f[GGX] - limit, "met": f[GGX] <= limit})
            if peers:
                bp = min(peers, key=peers.get)
                vs_peers.append({"view": v, "ggx_alpha": a, "ggx": f[GGX], "best_peer_mode": bp,
                                 "best_peer": peers[bp], "margin": f[GGX] - peers[bp],
                                 "met": f[GGX] <= peers[bp]})
            th = m[GGX]["floor_luminance_ratio_thirds"]
            ok = all(r is not None and abs(r - 1) <= ENERGY_TOLERANCE for r in th)
            worst = max((abs(r - 1) for r in th if r is not None), default=None)
            energy.append({"view": v, "ggx_alpha": a, "ratio": m[GGX]["floor_luminance_ratio"], "thirds": th,
                           "worst_deviation": worst, "met": ok})

    def summary(rule: str, rows: list[dict], key: str = "met") -> dict:
        return {"rule": rule, "measured": bool(rows), "rows": rows,
                "met": (all(r[key] for r in rows) if rows else None),
                "missed": sum(1 for r in rows if not r[key])}

    return {
        "glossy128_vs_mirror": {"rule": "floor FLIP of glossy-128 <= 0.6 x mirror's, GGX 0.05 and 0.1, every view",
                                "rows": t1, "met": bool(t1) and all(r["met"] for r in t1)},
        "best_vs_noise_and_peers": {"rule": "best of ours (ggx, mirror, glossy-*) <= noise floor + 0.03 on the floor, "
                                            "and below every peer",
                                    "rows": t2,
                                    "met": bool(t2) and all(r["within_noise"] and r["beats_peers"] is not False for r in t2)},
        "ggx_fidelity": summary(f"ggx floor FLIP <= noise floor + 0.03 = {limit:.4f} on every case", fid),
        "ggx_vs_calibrated_peers": summary("ggx floor FLIP <= every calibrated peer's on every case", vs_peers),
        "ggx_energy_thirds": summary(f"ggx floor luminance / reference within {ENERGY_TOLERANCE:.0%} in each third "
                                     "(top, middle, bottom) of the floor mask's rows, every case", energy),
    }


def _fmt(x, spec=".4f") -> str:
    return "-" if x is None else format(x, spec)


def markdown(r: dict) -> str:
    c = r["config"]
    n = r["noise_floor"]
    lines = [
        "# glossy against Mitsuba 3: FLIP report",
        "",
        f"{c['size'][0]}x{c['size'][1]}, {c['spp']} spp, Mitsuba {c['mitsuba']} ({c['variant']}), "
        f"{'quick' if c['quick'] else 'full'} run, {r['seconds']:.0f} s, {r['renders']} glossy runs. "
        f"Calibration on `{c['calibration_view']}` (paper model: {c['calibration_mode']} fade rate; peers: "
        f"blur size and Fresnel); other views are held out.",
        "",
        f"Noise floor (two seeds, `{n['view']}`, GGX {n['ggx_alpha']}): floor {n['flip_floor']:.4f}, "
        f"image {n['flip_image']:.4f}.",
        "",
        "Each view's own reference noise (two seeds, GGX " + f"{n['ggx_alpha']}, floor; the targets use the noise floor above): "
        + ", ".join(f"`{v}` {x:.4f}" for v, x in n.get("flip_floor_by_view", {}).items()) + ".",
        "",
        f"Paper-model mapping: `{r['mapping']['formula']}` with k0 = {r['mapping']['k0']:.3f}, p = {r['mapping']['p']:.3f}.",
        "",
    ]
    if c["modes_missing"]:
        lines += [f"Modes not available in this `glossy render`: {', '.join(c['modes_missing'])}.", ""]
    ms = c["modes"]
    by = _rows_by_case(r["cases"])

    def table(title: str, cell) -> None:
        nonlocal lines
        lines += [f"## {title}", "", "| view | GGX alpha | " + " | ".join(ms) + " |", "|---|---:|" + "---:|" * len(ms)]
        for (v, a), m in by.items():
            tag = v + ("" if v == c["calibration_view"] else " (held out)")
            lines.append(f"| {tag} | {a:g} | " + " | ".join(cell(m[k]) if k in m else "-" for k in ms) + " |")
        lines.append("")

    table("Floor FLIP (lower is better)", lambda x: f"{x['flip_floor']:.4f}")
    table("Whole-image FLIP", lambda x: f"{x['flip_image']:.4f}")
    table("Floor luminance, ours / reference (mean linear luminance over the floor)",
          lambda x: _fmt(x["floor_luminance_ratio"], ".3f"))
    table("Floor luminance per third of the floor's rows, ours / reference (top / middle / bottom)",
          lambda x: " / ".join(_fmt(t, ".2f") for t in x["floor_luminance_ratio_thirds"]))
    band = c.get("contact_band")
    if band:
        lines += [f"Contact band: the floor within {band['px']} px beside and above the contact lines (cut "
                  f"{band['cut_height_eye_heights']:g} eye heights above the floor), pixels per view: "
                  + ", ".join(f"`{v}` {n}" for v, n in band["pixels"].items()) + ".", ""]
        lines += ["Its noise, one reference seed over the other (GGX " + f"{n['ggx_alpha']}): "
                  + ", ".join(f"`{v}` {_fmt(x, '.3f')}" for v, x in n.get("contact_band_ratio_by_view", {}).items())
                  + ".", ""]
        table("Contact band, reflected light ours / reference (mean linear luminance in the band)",
              lambda x: _fmt(x.get("contact_band_ratio"), ".3f"))

    t = r["targets"]
    lines += ["## Targets", ""]
    for key in ("ggx_fidelity", "ggx_vs_calibrated_peers", "ggx_energy_thirds"):
        s = t[key]
        state = "not measured (no ggx mode)" if not s["measured"] else ("met" if s["met"] else f"NOT met ({s['missed']} of {len(s['rows'])} cases missed)")
        lines += [f"**{s['rule']}**: {state}", ""]
    if t["ggx_fidelity"]["measured"]:
        lines += ["| view | GGX alpha | ggx | noise + 0.03 | best peer | ggx - best peer | luminance thirds | |",
                  "|---|---:|---:|---:|---|---:|---|---|"]
        vp = {(x["view"], x["ggx_alpha"]): x for x in t["ggx_vs_calibrated_peers"]["rows"]}
        en = {(x["view"], x["ggx_alpha"]): x for x in t["ggx_energy_thirds"]["rows"]}
        for row in t["ggx_fidelity"]["rows"]:
            k = (row["view"], row["ggx_alpha"])
            p, e = vp.get(k), en.get(k)
            miss = [name for name, ok in (("fidelity", row["met"]), ("peers", p["met"] if p else True),
                                          ("energy", e["met"] if e else True)) if not ok]
            lines.append(f"| {row['view']} | {row['ggx_alpha']:g} | {row['ggx']:.4f} | {row['limit']:.4f} | "
                         f"{(p['best_peer_mode'] + ' ' + format(p['best_peer'], '.4f')) if p else '-'} | "
                         f"{_fmt(p['margin'] if p else None, '+.4f')} | "
                         f"{' / '.join(_fmt(x, '.2f') for x in e['thirds']) if e else '-'} | "
                         f"{'missed: ' + ', '.join(miss) if miss else 'met'} |")
        lines.append("")
    lines += [f"**{t['glossy128_vs_mirror']['rule']}**: {'met' if t['glossy128_vs_mirror']['met'] else 'NOT met'}. "
              f"**{t['best_vs_noise_and_peers']['rule']}**: {'met' if t['best_vs_noise_and_peers']['met'] else 'NOT met'}.", ""]

    if r["calibration"]:
        lines += ["## Calibration of the paper model (`paper`, floor FLIP per fade rate)", "",
                  "| GGX alpha | alpha_deg | " + " | ".join(f"k={g['fade_rate']:g}" for g in r["calibration"][0]["grid"]) + " | best k |",
                  "|---:|---:|" + "---:|" * (len(r["calibration"][0]["grid"]) + 1)]
        for cal in r["calibration"]:
            lines.append(f"| {cal['ggx_alpha']:g} | {cal['alpha_deg']:.2f} | " +
                         " | ".join(f"{g['flip_floor']:.4f}" for g in cal["grid"]) + f" | {cal['best_fade_rate']:g} |")
        lines.append("")
    pc = r["peer_calibration"]
    if pc["tables"]:
        lines += ["## Calibration of the peers (`paper`): chosen alpha_deg and Fresnel per GGX alpha", "",
                  "| GGX alpha | " + " | ".join(pc["tables"]) + " |", "|---:|" + "---|" * len(pc["tables"])]
        alphas = [e["ggx_alpha"] for e in next(iter(pc["tables"].values()))]
        for i, a in enumerate(alphas):
            cells = []
            for p, rows in pc["tables"].items():
                e = rows[i]
                cells.append(f"{e['alpha_deg']:g} deg, Fresnel {'on' if e['fresnel'] else 'off'} ({e['flip_floor_paper']:.4f})")
            lines.append(f"| {a:g} | " + " | ".join(cells) + " |")
        lines.append("")
        for p, f in pc["fits"].items():
            if f:
                lines.append(f"- {p}: `{f['formula']}`, s = {f['s']:.4f}, q = {f['q']:.3f}")
        lines += ["", "Floor FLIP on `paper` per blur (Fresnel on / off):", ""]
        grid = sorted({g["alpha_deg"] for g in pc["grids"][0]["grid"]})
        lines += ["| peer | GGX alpha | " + " | ".join(f"{d:g} deg" for d in grid) + " |",
                  "|---|---:|" + "---:|" * len(grid)]
        for g in pc["grids"]:
            cell = {(x["alpha_deg"], x["fresnel"]): x["flip_floor"] for x in g["grid"]}
            lines.append(f"| {g['peer']} | {g['ggx_alpha']:g} | " + " | ".join(
                f"{_fmt(cell.get((d, True)), '.3f')} / {_fmt(cell.get((d, False)), '.3f')}" for d in grid) + " |")
        lines.append("")
    if r.get("pareto") and "error" in r["pareto"]:
        lines += ["## Pareto", "", f"Failed: {r['pareto']['error']}", ""]
    elif r.get("pareto"):
        p = r["pareto"]
        lines += ["## Pareto: floor FLIP against frame time", "", f"Front: {', '.join(p['front'])}.", "",
                  "| configuration | frame ms | x mirror | floor FLIP | front |", "|---|---:|---:|---:|:---:|"]
        for pt in sorted(p["points"], key=lambda x: x["frame_ms"]):
            lines.append(f"| {pt['label']} | {pt['frame_ms']:.1f} | {_fmt(pt['ratio_to_mirror'], '.3f')} | "
                         f"{pt['flip_floor']:.4f} | {'yes' if pt['on_front'] else ''} |")
        lines += ["", f"Frame time: ratio to the mirror of the same bench run times the median mirror "
                      f"({p.get('clock') or 'default'} clock)."]
        lines += ["", "Plot: `pareto.png`.", ""]
    lines += ["Pictures (ours | Mitsuba | FLIP) are in `pictures/`.", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
