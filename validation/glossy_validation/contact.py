"""The contact band (issue 20, item 5; docs/environment.md): the reflected light in a band of
floor beside and above the lines where objects meet the floor, ours over the path tracer's.

A floor point just behind an object's base cannot reflect that object: a path tracer shows no
light there but the environment's, and a filter that gathers across the contact (a halo) puts
too much there. With `--floor-texture off` and `--shading unlit` the floor's pixels hold only
what it reflects, so the band's mean linear luminance, ours over the reference's, is the measure.

The contact lines come from the export's geometry, not from the picture: every triangle of
every mesh but the floor is cut by the plane `CONTACT_HEIGHT` eye heights above the floor, and
the cuts (segments along each object's base) are projected with the export's camera. A contact
pixel counts where the floor mask holds a pixel in its 3x3 neighbourhood (the base is seen
against the floor; the hidden back of a base projects onto the object itself). The band holds
the floor pixels within `band_px` columns of a contact pixel and at most `band_px` rows above
it (at or above its row: behind the contact in depth), minus those with a contact pixel at most
`IN_FRONT_REACH * band_px` rows above them in their own column (in front of a contact: the
object's own reflection, which the floor-wide measures already weigh), each connected contact
line on its own, and minus the floor pixels touching anything else (where the reference's box
pixel filter mixes the silhouette in, and ours does not). The column stands for
the floor line through the eye's foot, which it is exactly for a level camera.

CI's check (`python -m glossy_validation.contact REPORT.json [--alphas 0,0.05,0.2]`): every ggx
case of the report at those alphas, cathedral and glTF scenes alike, has its band within
`BAND_FACTOR` of the reference's either way. Exits 1 naming each miss, 2 without such a case.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from . import compare
from .export import Export

#: Height of the cut above the floor, in eye heights (1.65 cm at the cathedral's 1.65 m): low
#: enough to be the base, high enough that a base lying on the floor plane itself is cut.
CONTACT_HEIGHT = 0.01
#: The band's reach in image heights (7 px at the quick 240 rows, 15 at the full 512): the same
#: angle in both, about the paper model's 10 px glow of the issue at its size.
BAND_FRACTION = 0.03
#: The bound, ours / reference within [1 / BAND_FACTOR, BAND_FACTOR]: issue 20's target for
#: halos at contacts. The band is small (175 to 555 pixels on the quick views of
#: docs/environment.md), so its own noise matters: two reference seeds give 0.98 to 1.00 there
#: (the report's `contact_band_ratio_by_view`), a tenth of the bound's margin, and the sharp
#: modes, exact but for the pixel filter, 0.99 to 1.00: a pass or a miss is the reflection's.
BAND_FACTOR = 1.25


#: How far up its own column, in band reaches, a contact makes a floor pixel "in front" of it:
#: an object's reflection hangs below its contact line, and beside a steep line (the base of a
#: face seen nearly edge on, 3 rows per column on the quick BoxTextured view) it reaches that far
#: within the band's columns.
IN_FRONT_REACH = 3


def read_ply_triangles(path: Path) -> np.ndarray:
    """The triangles (T x 3 x 3, float64) of a `glossy export` PLY (binary little-endian,
    float vertex properties, `uchar int` faces of 3)."""
    data = Path(path).read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii").splitlines()
    vertices = faces = 0
    props: list[str] = []
    element = None
    for line in header:
        words = line.split()
        if words[:1] == ["element"]:
            element = words[1]
            if element == "vertex":
                vertices = int(words[2])
            elif element == "face":
                faces = int(words[2])
        elif words[:1] == ["property"] and element == "vertex":
            if words[1] != "float":
                raise ValueError(f"{path}: vertex property {line!r} is not a float")
            props.append(words[2])
    stride = len(props)
    verts = np.frombuffer(data, dtype="<f4", count=vertices * stride, offset=end).reshape(vertices, stride)
    xyz = verts[:, [props.index("x"), props.index("y"), props.index("z")]].astype(np.float64)
    record = np.dtype([("n", "u1"), ("i", "<i4", (3,))])
    face = np.frombuffer(data, dtype=record, count=faces, offset=end + vertices * stride * 4)
    if faces and not (face["n"] == 3).all():
        raise ValueError(f"{path}: a face is not a triangle")
    return xyz[face["i"]]


def plane_cuts(triangles: np.ndarray, normal: np.ndarray, offset: float, height: float) -> np.ndarray:
    """The segments (S x 2 x 3) where the triangles cross the plane `height` above the plane
    (`normal . p + offset = 0`)."""
    h = triangles @ normal + offset - height  # T x 3, signed height above the cut
    crosses, points = [], []
    for a, b in ((0, 1), (1, 2), (2, 0)):
        ha, hb = h[:, a], h[:, b]
        cross = (ha * hb < 0) | ((ha == 0) & (hb != 0))
        t = np.where(cross, ha / np.where(cross, ha - hb, 1.0), 0.0)
        crosses.append(cross)
        points.append(triangles[:, a] + t[:, None] * (triangles[:, b] - triangles[:, a]))
    cross = np.stack(crosses, axis=1)  # T x 3
    pts = np.stack(points, axis=1)  # T x 3 x 3
    cut = cross.sum(axis=1) >= 2
    # The first two crossing edges of each cut triangle (a stable sort puts them first).
    first = np.argsort(~cross[cut], axis=1, kind="stable")[:, :2]
    return np.take_along_axis(pts[cut], first[:, :, None], axis=1)


def project(camera: dict, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates (N x 2, x right, y down, pixel (0, 0)'s corner at 0) of world points
    through the export's perspective camera, and whether each lies in front of its near plane."""
    eye = np.asarray(camera["eye"], dtype=np.float64)
    target = np.asarray(camera["target"], dtype=np.float64)
    up = np.asarray(camera.get("up", [0.0, 1.0, 0.0]), dtype=np.float64)
    f = target - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, up)
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    rel = points - eye
    z = rel @ f
    w, h = float(camera["width"]), float(camera["height"])
    tan_half = math.tan(math.radians(float(camera["fov_y_deg"])) / 2.0)
    zs = np.where(z > 1e-9, z, 1.0)
    ndc_x = (rel @ s) / (zs * tan_half * (w / h))
    ndc_y = (rel @ u) / (zs * tan_half)
    px = np.stack([(ndc_x + 1.0) * 0.5 * w, (1.0 - ndc_y) * 0.5 * h], axis=-1)
    return px, z > float(camera.get("near_m", 1e-3))


def contact_pixels(export: Export, shape: tuple[int, int]) -> np.ndarray:
    """Boolean image of the pixels the contact lines cross (before the visibility test)."""
    img = np.zeros(shape, dtype=bool)
    floor = export.floor
    cam = export.camera
    if floor is None or cam.get("projection", "perspective") != "perspective":
        return img
    normal = np.asarray(floor["plane"]["normal"], dtype=np.float64)
    offset = float(floor["plane"]["offset"])
    height = CONTACT_HEIGHT * float(floor["eye_height_m"])
    hgt, wid = shape
    for m in export.doc["meshes"]:
        if m.get("is_floor"):
            continue
        segs = plane_cuts(read_ply_triangles(export.root / m["file"]), normal, offset, height)
        if segs.size == 0:
            continue
        px, front = project(cam, segs.reshape(-1, 3))
        px = px.reshape(-1, 2, 2)
        front = front.reshape(-1, 2).all(axis=1)
        for (a, b), ok in zip(px, front):
            if not ok:
                continue
            n = int(math.ceil(np.abs(b - a).max() * 2.0)) + 1
            if n > 4 * (wid + hgt):  # a segment reaching far off screen: clip by sampling
                n = 4 * (wid + hgt)
            t = np.linspace(0.0, 1.0, n)[:, None]
            pts = np.floor(a + t * (b - a)).astype(np.int64)
            keep = (pts[:, 0] >= 0) & (pts[:, 0] < wid) & (pts[:, 1] >= 0) & (pts[:, 1] < hgt)
            img[pts[keep, 1], pts[keep, 0]] = True
    return img


def _shift_or(img: np.ndarray, dys: range, dxs: range) -> np.ndarray:
    """out[y, x] = any img[y + dy, x + dx] over the offsets (outside the image: False)."""
    h, w = img.shape
    out = np.zeros_like(img)
    for dy in dys:
        for dx in dxs:
            ys, yd = (slice(dy, h), slice(0, h - dy)) if dy >= 0 else (slice(0, h + dy), slice(-dy, h))
            xs, xd = (slice(dx, w), slice(0, w - dx)) if dx >= 0 else (slice(0, w + dx), slice(-dx, w))
            out[yd, xd] |= img[ys, xs]
    return out


def band_px(height: int) -> int:
    """The band's reach in pixels for an image `height` rows tall."""
    return max(3, round(BAND_FRACTION * height))


def components(pixels: np.ndarray) -> list[np.ndarray]:
    """The 8-connected components of a boolean image, each as a boolean image."""
    left = set(zip(*np.nonzero(pixels)))
    out = []
    while left:
        stack = [left.pop()]
        comp = np.zeros_like(pixels)
        while stack:
            y, x = stack.pop()
            comp[y, x] = True
            for dy in (-1, 0, 1):
                for dx in (-1, 0, 1):
                    q = (y + dy, x + dx)
                    if q in left:
                        left.remove(q)
                        stack.append(q)
        out.append(comp)
    return out


def band_mask(contacts: np.ndarray, floor: np.ndarray, reach: int) -> np.ndarray:
    """The band (module docs) of the contact pixels `contacts` on the floor mask `floor`: the
    union over each connected contact line (one object's base) of its own band, so a pixel
    beside a near column's base stays in that base's band when a far column's base lies above
    it on screen."""
    near_floor = _shift_or(floor, range(-1, 2), range(-1, 2))
    # The reference's pixels integrate over their square (a box reconstruction filter), ours
    # sample the centre: a floor pixel beside a silhouette holds part of the object there and
    # not here. The band keeps the floor whose 3x3 neighbourhood is floor.
    inner = ~_shift_or(~floor, range(-1, 2), range(-1, 2))
    band = np.zeros_like(floor)
    for line in components(contacts & near_floor):
        above = _shift_or(line, range(0, reach + 1), range(-reach, reach + 1))
        in_front = _shift_or(line, range(-IN_FRONT_REACH * reach, 0), range(0, 1))
        band |= inner & above & ~in_front
    return band


def band_ratio(ours: np.ndarray, reference: np.ndarray, band: np.ndarray) -> float | None:
    """Mean linear luminance of ours over the reference's in the band (None: empty band, or a
    black reference there)."""
    return compare.luminance_ratio(ours, reference, band)


def band_misses(report: dict, alphas: list[float]) -> tuple[list[str], int]:
    """The ggx cases at `alphas` whose contact band is beyond `BAND_FACTOR` either way, and how
    many cases had a band to check."""
    out, found = [], 0
    for case in report["cases"]:
        if case["mode"] != "ggx" or not any(abs(case["ggx_alpha"] - a) < 1e-9 for a in alphas):
            continue
        band = case.get("contact_band_ratio")
        if band is None:
            continue
        found += 1
        if not 1.0 / BAND_FACTOR <= band <= BAND_FACTOR:
            out.append(f"{case['view']} GGX {case['ggx_alpha']:g}: contact band light / reference "
                       f"{band:.3f}, not within {BAND_FACTOR}x")
    return out, found


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m glossy_validation.contact",
                                 description="CI's contact-band check of a validation report")
    ap.add_argument("report", type=Path)
    ap.add_argument("--alphas", type=lambda s: [float(x) for x in s.split(",")], default=[0.0, 0.05, 0.2])
    args = ap.parse_args(argv)
    found_misses, found = band_misses(json.loads(args.report.read_text()), args.alphas)
    if found == 0:
        print(f"contact-band check: no ggx case with a band at alphas {args.alphas} in {args.report}",
              file=sys.stderr)
        return 2
    for m in found_misses:
        print(f"contact-band check: {m}", file=sys.stderr)
    if found_misses:
        return 1
    print(f"contact-band check: {found} case(s) within {BAND_FACTOR}x of the reference")
    return 0


if __name__ == "__main__":
    sys.exit(main())
