"""Unit tests of the validation package that need no glossy binary (Mitsuba and FLIP are used
where installed, as scripts/validate installs them; otherwise those tests are skipped)."""

import json
import math
import struct
from pathlib import Path

import numpy as np
import pytest

from glossy_validation import compare, export, mapping


def test_mapping_recovers_a_power_law_and_handles_smooth_floors():
    truth = mapping.Mapping(k0=30.0, p=-0.5)
    best = {a: truth.params(a)[1] for a in (0.02, 0.05, 0.1)}
    fitted = mapping.fit(best)
    assert math.isclose(fitted.k0, 30.0, rel_tol=1e-9)
    assert math.isclose(fitted.p, -0.5, abs_tol=1e-9)
    assert fitted.params(0.0) == (0.0, 0.0)
    alpha_deg, _ = fitted.params(0.05)
    assert math.isclose(alpha_deg, math.degrees(math.atan(0.05)))
    assert mapping.fit({0.05: 12.0}) == mapping.Mapping(12.0, 0.0)
    with pytest.raises(ValueError):
        mapping.fit({0.0: 5.0})


def test_mean_flip_uses_the_mask_and_rejects_an_empty_one():
    err = np.zeros((4, 4), dtype=np.float32)
    err[2:, :] = 1.0
    mask = np.zeros((4, 4), dtype=bool)
    mask[2:, :2] = True
    assert compare.mean_flip(err) == 0.5
    assert compare.mean_flip(err, mask) == 1.0
    with pytest.raises(ValueError):
        compare.mean_flip(err, np.zeros((4, 4), dtype=bool))
    m = compare.floor_mask(np.stack([np.eye(3)] * 3, axis=-1))
    assert m.sum() == 3 and m[1, 1]


def test_magma_runs_dark_to_bright():
    c = compare.magma(np.array([[0.0, 0.5, 1.0]]))
    assert c.shape == (1, 3, 3)
    assert c[0, 0].sum() < c[0, 1].sum() < c[0, 2].sum()


def write_tiny_export(root: Path) -> None:
    """An emitting quad standing on a floor quad, in the documented format."""
    (root / "meshes").mkdir(parents=True)
    (root / "textures").mkdir()

    def ply(path, verts, faces):
        head = (
            "ply\nformat binary_little_endian 1.0\n"
            f"element vertex {len(verts)}\n"
            + "".join(f"property float {p}\n" for p in ("x", "y", "z", "nx", "ny", "nz", "u", "v"))
            + f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n"
        )
        body = b"".join(struct.pack("<8f", *v) for v in verts)
        body += b"".join(struct.pack("<B3i", 3, *f) for f in faces)
        path.write_bytes(head.encode() + body)

    # Floor: y = 0, x in [-4, 4], z in [-20, 0], normal +y, CCW seen from above.
    ply(root / "meshes/000-floor.ply",
        [(-4, 0, 0, 0, 1, 0, 0, 0), (4, 0, 0, 0, 1, 0, 1, 0), (4, 0, -20, 0, 1, 0, 1, 1), (-4, 0, -20, 0, 1, 0, 0, 1)],
        [(0, 1, 2), (0, 2, 3)])
    # Wall at z = -10 facing +z (towards the camera), 0..3 m high.
    ply(root / "meshes/001-wall.ply",
        [(-2, 0, -10, 0, 0, 1, 0, 1), (2, 0, -10, 0, 0, 1, 1, 1), (2, 3, -10, 0, 0, 1, 1, 0), (-2, 3, -10, 0, 0, 1, 0, 0)],
        [(0, 1, 2), (0, 2, 3)])
    doc = {
        "format": "glossy-export", "version": 1,
        "scene": {"name": "tiny", "source": "test", "content_hash": "0", "triangles": 4},
        "camera": {"view": "custom", "eye": [0, 1.65, 0], "target": [0, 1.0, -10], "up": [0, 1, 0],
                   "fov_y_deg": 60, "width": 48, "height": 32, "aspect": 1.5, "near_m": 0.05, "far_m": 500},
        "background_linear_rgb": [0.0, 0.0, 0.0],
        "floor": {"mesh": 0, "plane": {"normal": [0, 1, 0], "offset": 0}, "eye_height_m": 1.65,
                  "material": {"model": "dielectric", "ior": 1.5, "alpha_deg": 5, "fade_rate": 30, "fresnel": True},
                  "texture_shown": False},
        "render": {"mode": "glossy"},
        "materials": [{"name": "floor", "base_color_factor": [1, 1, 1, 1], "texture": None, "unlit": False},
                      {"name": "wall", "base_color_factor": [0.8, 0.8, 0.8, 1], "texture": None, "unlit": False}],
        "meshes": [{"name": "floor", "file": "meshes/000-floor.ply", "material": 0, "vertices": 4, "triangles": 2, "is_floor": True},
                   {"name": "wall", "file": "meshes/001-wall.ply", "material": 1, "vertices": 4, "triangles": 2, "is_floor": False}],
    }
    (root / "scene.json").write_text(json.dumps(doc))


def test_export_loads_checks_and_hashes(tmp_path):
    write_tiny_export(tmp_path / "e")
    e = export.load(tmp_path / "e")
    assert e.size == (48, 32)
    h = export.content_hash(tmp_path / "e")
    assert h == export.content_hash(tmp_path / "e")
    (tmp_path / "e/meshes/001-wall.ply").write_bytes(b"changed")
    assert export.content_hash(tmp_path / "e") != h
    (tmp_path / "e/meshes/001-wall.ply").unlink()
    with pytest.raises(export.ExportError):
        export.load(tmp_path / "e")
    with pytest.raises(export.ExportError):
        export.load(tmp_path / "missing")


def test_flip_is_zero_for_identical_and_positive_for_different_images():
    pytest.importorskip("flip_evaluator")
    rng = np.random.default_rng(1)
    a = rng.random((32, 48, 3), dtype=np.float32)
    assert compare.flip_map(a, a).max() == 0.0
    b = np.clip(a + 0.3, 0, 1)
    assert compare.mean_flip(compare.flip_map(a, b)) > 0.05


def test_mitsuba_reflects_the_wall_in_the_floor_and_roughness_spreads_it(tmp_path):
    pytest.importorskip("mitsuba")
    from glossy_validation import reference

    write_tiny_export(tmp_path / "e")
    e = export.load(tmp_path / "e")
    smooth = reference.render_linear(e, 0.0, spp=16, seed=1)
    rough = reference.render_linear(e, 0.3, spp=16, seed=1)
    assert smooth.shape == (32, 48, 3)
    # The wall (0.8 emitted) is seen directly just above the image centre.
    assert abs(smooth[14, 24].mean() - 0.8) < 0.05
    # Below the horizon, the floor shows the wall's reflection, weak (Fresnel) but present.
    floor_px = smooth[24, 24].mean()
    assert 0.01 < floor_px < 0.5
    # A rough floor spreads the reflection sideways, beyond the wall's mirror image (columns
    # 15-16), where the smooth floor reflects only the black background.
    beside_smooth = smooth[20:27, 15:17].sum()
    beside_rough = rough[20:27, 15:17].sum()
    assert beside_smooth < 1e-6 < beside_rough
    # Cache: the second request is served from disk and equal.
    img, cached = reference.reference(e, 0.0, 4, 3, tmp_path / "cache")
    img2, cached2 = reference.reference(e, 0.0, 4, 3, tmp_path / "cache")
    assert not cached and cached2 and np.array_equal(img, img2)


def test_mitsuba_multiplies_the_emission_by_vertex_colours(tmp_path):
    pytest.importorskip("mitsuba")
    from glossy_validation import reference

    root = tmp_path / "e"
    write_tiny_export(root)
    # The wall again, its vertices red-orange (x y z nx ny nz u v r g b a, as glossy export
    # writes a mesh with COLOR_0), under a base colour factor of 0.8.
    head = (
        "ply\nformat binary_little_endian 1.0\nelement vertex 4\n"
        + "".join(f"property float {p}\n" for p in ("x", "y", "z", "nx", "ny", "nz", "u", "v", "r", "g", "b", "a"))
        + "element face 2\nproperty list uchar int vertex_indices\nend_header\n"
    )
    corners = [(-2, 0, -10, 0, 1), (2, 0, -10, 1, 1), (2, 3, -10, 1, 0), (-2, 3, -10, 0, 0)]
    body = b"".join(struct.pack("<12f", x, y, z, 0, 0, 1, u, v, 1.0, 0.5, 0.0, 1.0) for x, y, z, u, v in corners)
    body += b"".join(struct.pack("<B3i", 3, *f) for f in [(0, 1, 2), (0, 2, 3)])
    (root / "meshes/001-wall.ply").write_bytes(head.encode() + body)
    doc = json.loads((root / "scene.json").read_text())
    doc["meshes"][1]["vertex_colors"] = True
    (root / "scene.json").write_text(json.dumps(doc))
    e = export.load(root)
    img = reference.render_linear(e, 0.0, spp=16, seed=1)
    # The wall seen directly: colour x factor, (0.8, 0.4, 0); before, it emitted 0.8 white.
    assert np.allclose(img[14, 24], [0.8, 0.4, 0.0], atol=0.05), img[14, 24]


def test_meshes_without_triangles_are_left_out_of_the_reference(tmp_path):
    pytest.importorskip("mitsuba")
    from glossy_validation import reference

    root = tmp_path / "e"
    write_tiny_export(root)
    doc = json.loads((root / "scene.json").read_text())
    head = (
        "ply\nformat binary_little_endian 1.0\nelement vertex 1\n"
        + "".join(f"property float {p}\n" for p in ("x", "y", "z", "nx", "ny", "nz", "u", "v"))
        + "element face 0\nproperty list uchar int vertex_indices\nend_header\n"
    )
    (root / "meshes/002-emptied.ply").write_bytes(head.encode() + struct.pack("<8f", 0, 0, 0, 0, 1, 0, 0, 0))
    doc["meshes"].append({"name": "emptied", "file": "meshes/002-emptied.ply", "material": 1,
                          "vertices": 1, "triangles": 0, "is_floor": False})
    (root / "scene.json").write_text(json.dumps(doc))
    img = reference.render_linear(export.load(root), 0.0, spp=4, seed=1)
    assert abs(img[14, 24].mean() - 0.8) < 0.05


def test_mean_luminance_decodes_srgb_over_the_mask():
    img = np.zeros((2, 2, 3), dtype=np.float32)
    img[0, 0] = 1.0
    img[1, 1] = 0.5
    mask = np.array([[True, False], [False, True]])
    # sRGB 0.5 is linear 0.214; white is 1.
    assert math.isclose(compare.mean_luminance(img, mask), (1.0 + 0.21404) / 2, rel_tol=1e-3)


def test_reference_hash_ignores_the_reflection_model_but_not_the_scene(tmp_path):
    write_tiny_export(tmp_path / "e")
    h = export.reference_hash(export.load(tmp_path / "e"))
    doc = json.loads((tmp_path / "e/scene.json").read_text())
    doc["render"] = {"mode": "glossy", "model": "ggx"}
    doc["floor"]["material"].update({"model": "ggx", "roughness": 0.05, "fade_rate": None})
    doc["materials"][0]["roughness"] = 0.3
    (tmp_path / "e/scene.json").write_text(json.dumps(doc))
    assert export.reference_hash(export.load(tmp_path / "e")) == h
    doc["floor"]["material"]["ior"] = 1.7
    (tmp_path / "e/scene.json").write_text(json.dumps(doc))
    assert export.reference_hash(export.load(tmp_path / "e")) != h
    doc["floor"]["material"]["ior"] = 1.5
    doc["camera"]["eye"] = [0, 1.7, 0]
    (tmp_path / "e/scene.json").write_text(json.dumps(doc))
    assert export.reference_hash(export.load(tmp_path / "e")) != h


def test_floor_flip_on_the_cropped_rows_equals_the_full_maps():
    pytest.importorskip("flip_evaluator")
    rng = np.random.default_rng(3)
    ref = rng.random((96, 64, 3), dtype=np.float32)
    test = np.clip(ref + rng.normal(0, 0.1, ref.shape).astype(np.float32), 0, 1)
    mask = np.zeros((96, 64), dtype=bool)
    mask[60:, :] = True
    full = compare.mean_flip(compare.flip_map(ref, test), mask)
    assert compare.floor_flip(ref, test, mask) == pytest.approx(full, abs=1e-6)


def _ggx_albedo_mc(theta_deg: float, a: float, n: int = 400_000, ior: float = 1.5) -> float:
    """Directional albedo of the GGX dielectric lobe (exact Fresnel, separable Smith masking),
    by Monte Carlo over NDF-sampled microfacet normals, independent of Mitsuba."""
    rng = np.random.default_rng(7)

    def fresnel(c):
        c = np.clip(c, 0.0, 1.0)
        ct = np.sqrt(np.maximum(0.0, 1.0 - (1.0 - c * c) / ior**2))
        rs, rp = (c - ior * ct) / (c + ior * ct), (ior * c - ct) / (ior * c + ct)
        return 0.5 * (rs * rs + rp * rp)

    def g1(c):
        c = np.clip(c, 1e-9, 1.0)
        return 2.0 / (1.0 + np.sqrt(1.0 + a * a * (1.0 - c * c) / (c * c)))

    t = math.radians(theta_deg)
    i = np.array([math.sin(t), 0.0, math.cos(t)])
    u1, u2 = rng.random(n), rng.random(n)
    tm, ph = np.arctan(a * np.sqrt(u1 / (1.0 - u1))), 2.0 * np.pi * u2
    m = np.stack([np.sin(tm) * np.cos(ph), np.sin(tm) * np.sin(ph), np.cos(tm)], axis=1)
    im = m @ i
    o_z = 2.0 * im * m[:, 2] - i[2]
    ok = (im > 0) & (o_z > 0)
    w = np.where(ok, fresnel(im) * g1(i[2]) * g1(o_z) * im / (i[2] * m[:, 2]), 0.0)
    return float(w.mean())


def test_the_reference_floor_reflects_the_ggx_albedo(tmp_path):
    """Under a white environment the reference floor's radiance is the lobe's directional albedo
    E(theta, a): at grazing angles far below Fresnel (GGX 0.2 at 80 degrees: 0.42 F), which is
    the energy loss the modes are measured against."""
    pytest.importorskip("mitsuba")
    from glossy_validation import reference

    write_tiny_export(tmp_path / "e")
    doc = json.loads((tmp_path / "e/scene.json").read_text())
    doc["background_linear_rgb"] = [1.0, 1.0, 1.0]
    doc["meshes"] = [m for m in doc["meshes"] if m["is_floor"]]
    (tmp_path / "e/scene.json").write_text(json.dumps(doc))
    e = export.load(tmp_path / "e")
    cam = e.camera
    w, h = e.size
    tan_half = math.tan(math.radians(cam["fov_y_deg"]) / 2)
    pitch = math.atan2(cam["eye"][1] - cam["target"][1], -cam["target"][2])
    for a in (0.05, 0.2):
        img = reference.render_linear(e, a, spp=128, seed=1)
        for row in (22, 28):
            below = pitch + math.atan((row + 0.5 - h / 2) / (h / 2) * tan_half)
            theta = 90.0 - math.degrees(below)
            got = float(img[row, w // 2 - 4:w // 2 + 4].mean())
            assert got == pytest.approx(_ggx_albedo_mc(theta, a), rel=0.04), (a, row, theta)


def test_a_tiled_texture_reflects_as_its_constant_colour(tmp_path):
    """A rough floor reflects a wall whose texture is one flat colour tiled eight times (UVs
    beyond [0, 1], as the cathedral's) exactly as it reflects the same wall untextured. Mitsuba's
    emitter sampling of textured area lights reaches only UVs inside [0, 1]; with it on, the
    tiled wall's reflection came out about 50 times too dark (module docs of reference.py)."""
    pytest.importorskip("mitsuba")
    from glossy_validation import reference

    def render(tiled: bool) -> np.ndarray:
        root = tmp_path / ("tiled" if tiled else "flat")
        write_tiny_export(root)
        doc = json.loads((root / "scene.json").read_text())
        if tiled:
            flat = np.full((4, 4, 3), 0.8, dtype=np.float32)
            reference.write_png_srgb(root / "textures/wall.png", reference.linear_to_srgb(flat))
            doc["materials"][1]["texture"] = "textures/wall.png"
            doc["materials"][1]["base_color_factor"] = [1, 1, 1, 1]
            # UVs 0..8 across the wall: eight tiles each way.
            wall = root / "meshes/001-wall.ply"
            data = bytearray(wall.read_bytes())
            start = data.index(b"end_header\n") + len(b"end_header\n")
            for i in range(4):
                off = start + i * 32 + 24
                u, v = struct.unpack_from("<2f", data, off)
                struct.pack_into("<2f", data, off, u * 8, v * 8)
            wall.write_bytes(bytes(data))
        (root / "scene.json").write_text(json.dumps(doc))
        return reference.render_linear(export.load(root), 0.2, spp=64, seed=1)

    flat, tiled = render(False), render(True)
    floor = (slice(20, 32), slice(12, 36))
    ref = float(flat[floor].mean())
    assert ref > 1e-3
    assert float(tiled[floor].mean()) == pytest.approx(ref, rel=0.05)
