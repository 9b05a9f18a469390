"""Validation of per-pixel roughness and normal maps (issue 23, docs/materials.md): a glTF floor
with its own `metallicRoughnessTexture` and/or `normalTexture` against a Mitsuba reference with
the same textures.

    python -m glossy_validation.materials --glossy BIN --scene FILE.gltf --out DIR
        [--eye X,Y,Z --target X,Y,Z] [--quick] [--spp N] [--cache DIR] [--check]

The reference's floor is exact for a texture of two roughness values (tiles and grout, as
`scripts/make-floor-gltf` writes): Mitsuba's `blendbsdf` of two GGX dielectrics over a perfect
absorber (`roughplastic` with a black substrate, as every reference here), weighted per point by
the texture's mask, bilinearly filtered as glossy samples it. A texture of more than two values
is refused (a blend of two lobes would not be that floor). A normal map wraps the floor in
Mitsuba's `normalmap` (its tangent frame, like glossy's, is +u and the normal crossed with it).

Ours: `glossy render` with the file's material (textures on), and, as the baseline of what glossy
did before, the floor's mean roughness as one constant without textures (`--roughness`). The report gives each
one's floor FLIP against the reference, the reference's own noise (two seeds), and the floor's
light against the reference's in each third of the floor (near, middle, far).
Writes DIR/materials.json, DIR/materials.md and DIR/materials-*.png (ours | Mitsuba | FLIP).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from . import cli, compare, export, reference

#: The targets of issue 23: floor FLIP within the noise + this, light within this per third.
FLIP_MARGIN = 0.03
ENERGY_TOLERANCE = 0.05


def two_levels(green: np.ndarray) -> tuple[float, float, np.ndarray]:
    """The two values of a two-valued texture channel (in [0, 1]) and its mask (1 at the
    larger); ValueError for another count."""
    levels = np.unique(np.round(green * 255.0).astype(np.int32))
    if len(levels) != 2:
        raise ValueError(
            f"the floor's roughness texture has {len(levels)} values; the reference blends two lobes, "
            "so it takes textures of exactly two (scripts/make-floor-gltf writes such floors)"
        )
    low, high = levels / 255.0
    mask = (np.round(green * 255.0) == levels[1]).astype(np.float32)
    return float(low), float(high), mask


def floor_bsdf(ex: export.Export) -> tuple[dict, dict]:
    """The Mitsuba BSDF of the export's textured floor, and what it was built from: a blend of
    two lobes by a two-valued roughness texture, or one lobe of the factor's roughness, inside
    Mitsuba's `normalmap` where the floor has a normal map (its X and Y scaled as glTF says)."""
    import mitsuba as mi

    floor = ex.floor or {}
    pbr = floor.get("pbr") or {}
    tex = pbr.get("metallic_roughness_texture")
    normal = pbr.get("normal_texture")
    if not (tex and tex.get("file")) and not (normal and normal.get("file")):
        raise ValueError("the export's floor has neither a metallic-roughness texture nor a normal map "
                         "(is the floor the file's own material?)")
    identity = (None, [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    for t in (tex, normal):
        if t and t.get("uv_transform") not in identity:
            raise ValueError("a floor texture has its own UV transform; the reference takes none")
    factor = float(pbr["perceptual_roughness"])
    ior = float(floor.get("material", {}).get("ior", 1.5))
    black = {"type": "rgb", "value": [0.0, 0.0, 0.0]}

    def lobe(alpha: float) -> dict:
        if alpha <= 0.0:
            return {"type": "plastic", "int_ior": ior, "ext_ior": 1.0, "diffuse_reflectance": black}
        return {"type": "roughplastic", "distribution": "ggx", "alpha": alpha, "int_ior": ior,
                "ext_ior": 1.0, "diffuse_reflectance": black}

    if tex and tex.get("file"):
        if float(pbr.get("metallic", 0.0)) * float(tex["metallic_range"][1]) > 0.0:
            raise ValueError("the reference's floor is a dielectric; this floor is partly metal")
        srgb_bytes = reference.read_png_srgb(ex.root / tex["file"])  # raw bytes / 255: data, not colour
        low, high, mask = two_levels(srgb_bytes[..., 1])
        roughness = [factor * low, factor * high]
        bsdf = {
            "type": "blendbsdf",
            "weight": _raw_bitmap(mask[..., None]),
            "bsdf_0": lobe(roughness[0] ** 2),
            "bsdf_1": lobe(roughness[1] ** 2),
        }
        rough_fraction = float(mask.mean())
    else:
        if float(pbr.get("metallic", 0.0)) > 0.0:
            raise ValueError("the reference's floor is a dielectric; this floor is partly metal")
        roughness = [factor, factor]
        bsdf = lobe(factor ** 2)
        rough_fraction = 0.0
    if normal and normal.get("file"):
        n = reference.read_png_srgb(ex.root / normal["file"]) * 2.0 - 1.0
        n[..., :2] *= float(normal.get("scale", 1.0))
        n /= np.linalg.norm(n, axis=-1, keepdims=True)
        bsdf = {"type": "normalmap", "normalmap": _raw_bitmap((n * 0.5 + 0.5).astype(np.float32)), "bsdf": bsdf}
    info = {"perceptual_roughness": roughness, "ggx_alpha": [r * r for r in roughness],
            "rough_fraction": rough_fraction, "ior": ior, "normal_map": bool(normal and normal.get("file"))}
    return bsdf, info


def _raw_bitmap(values: np.ndarray) -> dict:
    """A Mitsuba bitmap texture of linear data (no colour decoding), bilinear, repeating."""
    import mitsuba as mi

    return {"type": "bitmap", "bitmap": mi.Bitmap(np.ascontiguousarray(values.astype(np.float32))),
            "raw": True, "filter_type": "bilinear", "wrap_mode": "repeat"}


def render_reference(ex: export.Export, spp: int, seed: int, cache: Path) -> np.ndarray:
    """The textured floor's reference as sRGB in [0, 1], cached by export, spp and seed."""
    import hashlib
    import mitsuba as mi

    key = hashlib.sha256(json.dumps({
        "export": export.reference_hash(ex), "texture": export.content_hash(ex.root),
        "mitsuba": reference.mitsuba_version(), "variant": reference.init_mitsuba(),
        "spp": spp, "seed": seed, "floor": "blendbsdf of two roughplastic by the roughness mask, in normalmap",
    }, sort_keys=True).encode()).hexdigest()[:24]
    path = cache / f"material-ref-{key}.npy"
    if path.exists():
        return np.load(path)
    bsdf, _ = floor_bsdf(ex)
    d = reference.scene_dict(ex, 0.0, spp, seed)
    for i, m in enumerate(ex.doc["meshes"]):
        if m.get("is_floor") and f"mesh{i:03d}" in d:
            d[f"mesh{i:03d}"]["bsdf"] = bsdf
    scene = mi.load_dict(d)
    reference.vertex_radiance(ex, scene)
    img = np.array(mi.render(scene, spp=int(spp), seed=int(seed)), dtype=np.float32)[..., :3]
    srgb = reference.linear_to_srgb(img).astype(np.float32)
    cache.mkdir(parents=True, exist_ok=True)
    np.save(path, srgb)
    return srgb


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m glossy_validation.materials", description=__doc__.splitlines()[0])
    ap.add_argument("--glossy", type=Path, required=True)
    ap.add_argument("--scene", type=Path, required=True)
    ap.add_argument("--out", type=Path, default=Path("validation-out"))
    ap.add_argument("--eye", type=cli.parse_vec3)
    ap.add_argument("--target", type=cli.parse_vec3)
    ap.add_argument("--quick", action="store_true", help="300x240, 24 spp (full: 640x512, 64 spp)")
    ap.add_argument("--spp", type=int)
    ap.add_argument("--cache", type=Path)
    ap.add_argument("--check", action="store_true",
                    help="exit 1 unless the textured floor is nearer the reference (floor FLIP) than its mean "
                         "roughness as one constant (CI's check: the texture must help)")
    ap.add_argument("--environment", default=None, help="glossy's --environment (default: glossy's, studio for glTF files)")
    args = ap.parse_args(cli.join_coordinate_values(sys.argv[1:] if argv is None else argv))
    if (args.eye is None) != (args.target is None):
        ap.error("--eye and --target go together")
    if not args.scene.is_file():
        ap.error(f"--scene {args.scene}: no such file")
    w, h = (300, 240) if args.quick else (640, 512)
    spp = args.spp or (24 if args.quick else 64)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    cache = args.cache or out.parent / ".validation-cache"
    t0 = time.time()

    def log(msg: str) -> None:
        print(f"[{time.time() - t0:6.1f}s] {msg}", file=sys.stderr, flush=True)

    def glossy(cmd: list[str]) -> None:
        done = subprocess.run([str(args.glossy), *cmd], capture_output=True, text=True)
        if done.returncode != 0:
            raise RuntimeError(f"glossy {' '.join(cmd)} failed:\n{done.stderr}")

    view = ["--scene", str(args.scene)]
    if args.eye is not None:
        view += ["--eye", ",".join(f"{x:.9g}" for x in args.eye), "--target", ",".join(f"{x:.9g}" for x in args.target)]
    common = [*view, "--size", f"{w}x{h}", "--shading", "unlit", "--floor-texture", "off"]
    if args.environment is not None:
        common += ["--environment", args.environment]
    reference.init_mitsuba()
    with tempfile.TemporaryDirectory(prefix="glossy-materials-") as work_dir:
        work = Path(work_dir)
        glossy(["export", *common, "--out-dir", str(work / "export"), "--overwrite"])
        ex = export.load(work / "export")
        _, info = floor_bsdf(ex)
        glossy(["render", *common, "--debug-view", "stencil-mask", "--out", str(work / "mask.png")])
        mask = compare.floor_mask(reference.read_png_srgb(work / "mask.png"))
        refs = [render_reference(ex, spp, seed, cache) for seed in (1, 2)]
        log(f"references rendered ({spp} spp, two seeds)")
        noise = compare.mean_flip(compare.flip_map(refs[0], refs[1]), mask)
        # The baseline: the floor's mean perceptual roughness as one constant.
        f = info["rough_fraction"]
        mean_r = info["perceptual_roughness"][0] * (1 - f) + info["perceptual_roughness"][1] * f
        # --roughness and --metallic replace the floor's material, its textures included.
        runs = {"textured": [], "constant": ["--roughness", f"{mean_r ** 2:.6g}", "--metallic", "0"]}
        cases = []
        for name, extra in runs.items():
            path = work / f"{name}.png"
            glossy(["render", *common, "--mode", "glossy", "--model", "ggx", *extra, "--out", str(path)])
            ours = reference.read_png_srgb(path)
            err = compare.flip_map(refs[0], ours)
            case = {
                "ours": name,
                "flags": extra,
                "flip_floor": compare.mean_flip(err, mask),
                "floor_luminance_ratio_thirds": compare.luminance_ratio_thirds(ours, refs[0], mask),
            }
            case["met"] = case["flip_floor"] <= noise + FLIP_MARGIN and all(
                t is not None and abs(t - 1.0) <= ENERGY_TOLERANCE for t in case["floor_luminance_ratio_thirds"])
            cases.append(case)
            picture = np.concatenate([ours, refs[0], compare.magma(err)], axis=1)
            reference.write_png_srgb(out / f"materials-{name}.png", picture)
            log(f"{name}: floor FLIP {case['flip_floor']:.4f} (noise {noise:.4f}), thirds "
                + " / ".join("-" if t is None else f"{t:.3f}" for t in case["floor_luminance_ratio_thirds"]))
    report = {"scene": str(args.scene), "size": [w, h], "spp": spp, "floor": info, "noise_flip_floor": noise,
              "flip_margin": FLIP_MARGIN, "energy_tolerance": ENERGY_TOLERANCE, "cases": cases}
    (out / "materials.json").write_text(json.dumps(report, indent=1) + "\n")
    lines = [f"# Per-pixel roughness: {args.scene.name}", "",
             f"{w}x{h}, {spp} spp; floor roughness {info['perceptual_roughness']} (GGX alpha "
             f"{[round(a, 4) for a in info['ggx_alpha']]}), rough fraction {info['rough_fraction']:.3f}, "
             f"normal map {'yes' if info['normal_map'] else 'no'}; "
             f"reference noise (two seeds) {noise:.4f}.", "",
             "| ours | floor FLIP | limit | light by third (near / mid / far) | met |", "|---|---|---|---|---|"]
    for c in cases:
        thirds = " / ".join("-" if t is None else f"{t:.3f}" for t in c["floor_luminance_ratio_thirds"])
        lines.append(f"| {c['ours']} {' '.join(c['flags'])} | {c['flip_floor']:.4f} | {noise + FLIP_MARGIN:.4f} | {thirds} | {'yes' if c['met'] else 'no'} |")
    (out / "materials.md").write_text("\n".join(lines) + "\n")
    log(f"wrote {out / 'materials.md'}")
    if args.check:
        textured, constant = (c["flip_floor"] for c in cases)
        if not textured < constant:
            print(f"materials check: the textured floor's FLIP {textured:.4f} is not below the constant "
                  f"roughness's {constant:.4f}", file=sys.stderr)
            return 1
        print(f"materials check: textured floor FLIP {textured:.4f} < constant {constant:.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
