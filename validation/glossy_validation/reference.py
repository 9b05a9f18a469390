"""Path-traced references with Mitsuba 3, built from a glossy export and cached.

The comparison isolates the reflection (issue 4): every scene surface is an area emitter whose
radiance is its texture times its base colour (glossy's `--shading unlit`), with a black BSDF so
light does not bounce between surfaces; the floor emits nothing and is a GGX dielectric interface
(int_ior = the export's ior, 1.5) over a perfect absorber: Mitsuba's `roughplastic` (`plastic` for
GGX alpha 0) with a black substrate. That is the issue's "roughdielectric over an absorber": the
same Fresnel-weighted GGX reflection lobe, all refracted light absorbed, but sampled without
wasting the refracted fraction of the samples. What remains is exactly the reflection, the
quantity glossy's `--floor-texture off` renders. The background is a constant environment of
the export's background colour, as glossy clears to it.

Light is gathered by BSDF sampling only (Mitsuba's `direct` integrator with no emitter samples):
camera -> floor -> emitter is the longest path that carries light here, because every other
surface is black. Emitter sampling must stay off: Mitsuba's area emitter samples a textured
radiance through the texture's [0, 1] UV square and the mesh's UV parameterisation, so on tiled
meshes (UVs beyond [0, 1], as the cathedral's walls) it reaches only a sliver of the emitter while
multiple importance sampling still trusts its pdf. With the `path` integrator that made a GGX 0.2
floor 50 to 100 times too dark where it reflects distant tiled walls (0.0003 against 0.033 at the
`paper` view's bottom centre), and every rough reference of rounds 1 and 2 was wrong by that.
BSDF sampling alone is unbiased, agrees with `path` where the emitters are untextured
(tests/test_validation.py), and for a smooth floor is what `path` did anyway (a delta lobe takes
no emitter samples).
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from pathlib import Path

import numpy as np

from .export import Export, reference_hash

_LLVM_CANDIDATES = (
    "/usr/lib/x86_64-linux-gnu/libLLVM-19.so",
    "/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1",
    "/usr/lib/aarch64-linux-gnu/libLLVM-19.so",
)

_variant: str | None = None

#: Camera -> floor -> emitter by BSDF sampling only; see the module's docs for why emitter
#: sampling is off.
INTEGRATOR = {"type": "direct", "emitter_samples": 0, "bsdf_samples": 1}


def environment_emitter(export: Export) -> dict:
    """The scene's environment as a Mitsuba emitter: `constant` for a constant radiance (or,
    without an environment, the background colour glossy clears to), `envmap` for a map, with
    glossy's intensity as `scale` and its rotation about +Y as `to_world` (glossy maps
    directions as Mitsuba's envmap does: docs/environment.md)."""
    env = export.environment
    if env is None:
        return {"type": "constant", "radiance": {"type": "rgb", "value": list(export.doc["background_linear_rgb"])}}
    if env["type"] == "constant":
        return {"type": "constant", "radiance": {"type": "rgb", "value": list(env["radiance_linear_rgb"])}}
    import mitsuba as mi

    return {
        "type": "envmap",
        "filename": str(export.root / env["file"]),
        "scale": float(env["intensity"]),
        "to_world": mi.ScalarTransform4f().rotate([0.0, 1.0, 0.0], float(env["rotation_deg"])),
    }


def init_mitsuba(prefer: str = "llvm_ad_rgb") -> str:
    """Selects Mitsuba's variant once: `llvm_ad_rgb` (needs LLVM >= 16, Debian's libllvm19), else
    `scalar_rgb`. Returns the variant in use."""
    global _variant
    if _variant is not None:
        return _variant
    if "DRJIT_LIBLLVM_PATH" not in os.environ:
        for c in _LLVM_CANDIDATES:
            if Path(c).exists():
                os.environ["DRJIT_LIBLLVM_PATH"] = c
                break
    import mitsuba as mi

    variants = [prefer, "scalar_rgb"] if prefer != "scalar_rgb" else ["scalar_rgb"]
    last = None
    for v in variants:
        try:
            mi.set_variant(v)
            # Touch the JIT: a missing or too old LLVM fails here, not at set_variant.
            import drjit as dr

            _ = dr.sum(mi.Float([1.0, 2.0]))
            _variant = v
            return v
        except Exception as e:  # noqa: BLE001 - any failure means: try the next variant
            last = e
    raise RuntimeError(f"no usable Mitsuba variant ({last})")


def mitsuba_version() -> str:
    import mitsuba as mi

    return mi.__version__


def _srgb_to_linear(x: np.ndarray) -> np.ndarray:
    return np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(x: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 encoding of linear RGB, clipped to [0, 1]."""
    x = np.clip(x, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def read_png_srgb(path: Path) -> np.ndarray:
    """A PNG as float32 HxWx3 sRGB values in [0, 1] (alpha dropped)."""
    import mitsuba as mi

    bmp = mi.Bitmap(str(path))
    arr = np.array(bmp, copy=False)
    scale = 255.0 if arr.dtype == np.uint8 else 65535.0 if arr.dtype == np.uint16 else 1.0
    arr = arr.astype(np.float32) / scale
    if arr.ndim == 2:
        arr = np.stack([arr] * 3, axis=-1)
    return np.ascontiguousarray(arr[..., :3])


def write_png_srgb(path: Path, srgb: np.ndarray) -> None:
    """Writes float sRGB values in [0, 1] as an 8-bit PNG, atomically."""
    import mitsuba as mi

    data = (np.clip(srgb, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
    tmp = Path(str(path) + f".{os.getpid()}.partial.png")
    mi.Bitmap(np.ascontiguousarray(data), mi.Bitmap.PixelFormat.RGB).write(str(tmp))
    os.replace(tmp, path)


def _radiance(export: Export, material: dict):
    """Area-emitter radiance of a material: linear texture x base colour, or a constant, plus
    the material's constant emission (glossy adds `emissive_factor` unlit; an emissive
    *texture* is not reproduced here, see docs/export-format.md)."""
    import mitsuba as mi

    factor = np.array(material["base_color_factor"][:3], dtype=np.float32)
    emissive = np.zeros(3, dtype=np.float32)
    if not material.get("emissive_texture"):
        emissive = np.array(material.get("emissive_factor", [0.0, 0.0, 0.0]), dtype=np.float32)
    tex = material.get("texture")
    if not tex:
        return {"type": "rgb", "value": (factor + emissive).tolist()}
    srgb = read_png_srgb(export.root / tex)
    linear = (_srgb_to_linear(srgb) * factor + emissive).astype(np.float32)
    wrap = (material.get("sampler") or {}).get("wrap_u", "repeat")
    return {
        "type": "bitmap",
        "bitmap": mi.Bitmap(np.ascontiguousarray(linear)),
        "raw": True,
        "filter_type": "bilinear",
        "wrap_mode": {"clamp_to_edge": "clamp", "mirrored_repeat": "mirror"}.get(wrap, "repeat"),
    }


#: The mesh attribute holding a vertex-coloured emitter's radiance (see `vertex_radiance`).
VERTEX_RADIANCE = "vertex_radiance"


def _vertex_colored(export: Export, mesh: dict) -> bool:
    """Whether `mesh`'s emitter radiance comes from its vertex colours: the PLY carries them
    and its material is untextured. (Textured ones keep the texture alone: Mitsuba has no
    product of a bitmap and a mesh attribute, see docs/export-format.md.)"""
    material = export.doc["materials"][mesh["material"]]
    return bool(mesh.get("vertex_colors")) and not material.get("texture")


def vertex_radiance(export: Export, scene) -> None:
    """Gives each vertex-coloured emitter of the loaded `scene` its radiance attribute: glossy's
    `vertex colour x base_color_factor + emissive_factor` per vertex. Mitsuba's PLY loader reads
    the export's `r g b a` as a 4-channel `vertex_color`, which an emitter cannot use directly
    (mesh_attribute evaluates 1 or 3 channels); the product is linear in the colour, so baking
    it per vertex is exact under the barycentric interpolation glossy's rasteriser also does."""
    import mitsuba as mi

    wanted = {f"mesh{i:03d}": m for i, m in enumerate(export.doc["meshes"]) if _vertex_colored(export, m)}
    for shape in scene.shapes():
        mesh = wanted.get(shape.id())
        if mesh is None:
            continue
        material = export.doc["materials"][mesh["material"]]
        colors = np.array(mi.traverse(shape)["vertex_color"], dtype=np.float32).reshape(-1, 4)
        factor = np.array(material["base_color_factor"][:3], dtype=np.float32)
        emissive = np.array(material.get("emissive_factor", [0.0, 0.0, 0.0]), dtype=np.float32)
        radiance = (colors[:, :3] * factor + emissive).astype(np.float32).ravel()
        buffer = radiance.tolist() if mi.Float is float else mi.Float(radiance)
        shape.add_attribute(VERTEX_RADIANCE, 3, buffer)


def scene_dict(export: Export, ggx_alpha: float, spp: int, seed: int) -> dict:
    """The Mitsuba scene for `export` with a floor of GGX roughness `ggx_alpha` (0: smooth)."""
    import mitsuba as mi

    cam = export.camera
    w, h = export.size
    d: dict = {
        "type": "scene",
        "integrator": INTEGRATOR,
        "sensor": {
            "type": "perspective",
            "fov_axis": "y",
            "fov": float(cam["fov_y_deg"]),
            "near_clip": float(cam["near_m"]),
            "far_clip": float(cam["far_m"]),
            "to_world": mi.ScalarTransform4f().look_at(
                origin=cam["eye"], target=cam["target"], up=cam["up"]
            ),
            "film": {
                "type": "hdrfilm",
                "width": w,
                "height": h,
                "rfilter": {"type": "box"},
                "pixel_format": "rgb",
            },
            "sampler": {"type": "independent", "sample_count": int(spp), "seed": int(seed)},
        },
        "background": environment_emitter(export),
    }
    floor = export.floor
    ior = float(floor["material"]["ior"]) if floor else 1.5
    black = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.0, 0.0, 0.0]}}
    radiance_cache: dict[int, dict] = {}
    for i, m in enumerate(export.doc["meshes"]):
        if m.get("triangles") == 0:
            # Exports before the fix listed a mesh whose triangles all became the floor; a
            # PLY without faces makes Mitsuba refuse the scene, and it draws nothing.
            continue
        shape = {"type": "ply", "filename": str(export.root / m["file"]), "face_normals": False}
        if m.get("is_floor"):
            # A GGX dielectric interface over a perfect absorber. `roughplastic` with a black
            # substrate is exactly that: its specular lobe is the dielectric Fresnel term times
            # GGX, and with zero diffuse reflectance Mitsuba samples that lobe with probability 1,
            # where `roughdielectric` with nothing below would waste the 1 - F refracted samples.
            black_substrate = {"type": "rgb", "value": [0.0, 0.0, 0.0]}
            if ggx_alpha > 0:
                shape["bsdf"] = {
                    "type": "roughplastic",
                    "distribution": "ggx",
                    "alpha": float(ggx_alpha),
                    "int_ior": ior,
                    "ext_ior": 1.0,
                    "diffuse_reflectance": black_substrate,
                }
            else:
                shape["bsdf"] = {
                    "type": "plastic",
                    "int_ior": ior,
                    "ext_ior": 1.0,
                    "diffuse_reflectance": black_substrate,
                }
        elif _vertex_colored(export, m):
            # Filled in by `vertex_radiance` once the scene is loaded.
            shape["bsdf"] = black
            shape["emitter"] = {"type": "area", "radiance": {"type": "mesh_attribute", "name": VERTEX_RADIANCE}}
        else:
            mat = m["material"]
            if mat not in radiance_cache:
                radiance_cache[mat] = _radiance(export, export.doc["materials"][mat])
            shape["bsdf"] = black
            shape["emitter"] = {"type": "area", "radiance": radiance_cache[mat]}
        d[f"mesh{i:03d}"] = shape
    return d


def render_linear(export: Export, ggx_alpha: float, spp: int, seed: int) -> np.ndarray:
    """Renders the reference; float32 HxWx3 linear RGB."""
    import mitsuba as mi

    init_mitsuba()
    scene = mi.load_dict(scene_dict(export, ggx_alpha, spp, seed))
    vertex_radiance(export, scene)
    img = mi.render(scene, spp=int(spp), seed=int(seed))
    return np.array(img, dtype=np.float32)[..., :3]


def cache_key(export: Export, ggx_alpha: float, spp: int, seed: int) -> str:
    """Key of a reference: what of the export it depends on (export.reference_hash), Mitsuba's
    version and variant, and the render settings."""
    parts = {
        "export": reference_hash(export),
        "mitsuba": mitsuba_version(),
        "variant": init_mitsuba(),
        "ggx_alpha": round(float(ggx_alpha), 6),
        "spp": int(spp),
        "seed": int(seed),
        "integrator": "direct/bsdf-only/box/plastic-floor",
    }
    if any(_vertex_colored(export, m) for m in export.doc["meshes"]):
        # References of such exports rendered the colours white before; keys of the others
        # stay as they were.
        parts["vertex_colors"] = "emitter radiance multiplier"
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()[:24]


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _take_lock(lock: Path) -> bool:
    """Creates `lock` holding our pid; False while another live process holds it (a lock of a
    process that is gone is taken over)."""
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            try:
                holder = int(lock.read_text().strip() or "0")
            except (OSError, ValueError):
                holder = 0
            if holder and holder != os.getpid() and _pid_alive(holder):
                return False
            lock.unlink(missing_ok=True)
            continue
        with os.fdopen(fd, "w") as f:
            f.write(str(os.getpid()))
        return True
    return False


def reference(
    export: Export, ggx_alpha: float, spp: int, seed: int, cache_dir: Path, wait: bool = True
) -> tuple[np.ndarray | None, bool]:
    """The reference as sRGB in [0, 1], from the cache when present. Returns (image, cached).

    Several runs may share a cache: the one rendering a reference holds `KEY.lock`; the others
    wait for its result (or, with `wait=False`, return `(None, False)` at once, to come back
    later)."""
    cache_dir = Path(cache_dir)
    cache_dir.mkdir(parents=True, exist_ok=True)
    path = cache_dir / f"ref-{cache_key(export, ggx_alpha, spp, seed)}.npy"
    lock = path.with_suffix(".lock")
    while True:
        if path.exists():
            try:
                return np.load(path), True
            except (OSError, ValueError):
                path.unlink(missing_ok=True)
        if _take_lock(lock):
            break
        if not wait:
            return None, False
        time.sleep(2.0)
    try:
        if path.exists():
            return np.load(path), True
        srgb = linear_to_srgb(render_linear(export, ggx_alpha, spp, seed)).astype(np.float32)
        tmp = path.with_suffix(f".{os.getpid()}.partial.npy")
        np.save(tmp, srgb)
        os.replace(tmp, path)
        return srgb, False
    finally:
        lock.unlink(missing_ok=True)
