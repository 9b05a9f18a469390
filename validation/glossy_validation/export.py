"""Reading a `glossy export` folder (docs/export-format.md) and hashing it for the reference cache."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

FORMAT = "glossy-export"
VERSION = 1


class ExportError(Exception):
    """The folder is not a readable glossy export of a supported version."""


@dataclass(frozen=True)
class Export:
    """A loaded export: its folder and the parsed scene.json."""

    root: Path
    doc: dict

    @property
    def camera(self) -> dict:
        return self.doc["camera"]

    @property
    def floor(self) -> dict | None:
        return self.doc.get("floor")

    @property
    def environment(self) -> dict | None:
        """`environment.json` (a constant radiance or an equirectangular map), or None: the
        background colour is then the environment."""
        path = self.root / "environment.json"
        if not path.is_file():
            return None
        return json.loads(path.read_text())

    @property
    def size(self) -> tuple[int, int]:
        return int(self.camera["width"]), int(self.camera["height"])


def load(root: Path) -> Export:
    """Loads and checks `root/scene.json`; every referenced file must exist."""
    root = Path(root)
    path = root / "scene.json"
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise ExportError(f"cannot read {path}: {e}") from e
    if doc.get("format") != FORMAT or doc.get("version") != VERSION:
        raise ExportError(
            f"{path}: format {doc.get('format')!r} version {doc.get('version')!r}, "
            f"expected {FORMAT!r} version {VERSION}"
        )
    for key in ("camera", "meshes", "materials", "render", "background_linear_rgb"):
        if key not in doc:
            raise ExportError(f"{path}: missing `{key}`")
    for m in doc["meshes"]:
        if not (root / m["file"]).is_file():
            raise ExportError(f"{path}: mesh file {m['file']} is missing")
        if not 0 <= m["material"] < len(doc["materials"]):
            raise ExportError(f"{path}: mesh {m['name']} has no material {m['material']}")
    for mat in doc["materials"]:
        if mat.get("texture") and not (root / mat["texture"]).is_file():
            raise ExportError(f"{path}: texture file {mat['texture']} is missing")
    env_path = root / "environment.json"
    if env_path.is_file():
        try:
            env = json.loads(env_path.read_text())
        except ValueError as e:
            raise ExportError(f"cannot read {env_path}: {e}") from e
        if env.get("type") not in ("constant", "envmap"):
            raise ExportError(f"{env_path}: type {env.get('type')!r}, expected constant or envmap")
        if env["type"] == "envmap" and not (root / env["file"]).is_file():
            raise ExportError(f"{env_path}: map file {env['file']} is missing")
    return Export(root, doc)


def content_hash(root: Path) -> str:
    """SHA-256 over every file of the export (relative path and bytes, in sorted order)."""
    root = Path(root)
    h = hashlib.sha256()
    for p in sorted(q for q in root.rglob("*") if q.is_file()):
        rel = p.relative_to(root).as_posix()
        h.update(rel.encode() + b"\0")
        h.update(hashlib.sha256(p.read_bytes()).digest())
    return h.hexdigest()


def reference_hash(export: Export) -> str:
    """SHA-256 of what a reference depends on: the camera, the background, the materials, the
    meshes (their list and PLY files), the textures and the floor's mesh, plane and ior. Fields
    that only describe how glossy renders (`render`, the floor's model and its parameters such as
    roughness or fade rate) are left out, so a new reflection model does not invalidate the
    cache while the geometry and the camera stay the same."""
    doc = export.doc
    floor = doc.get("floor") or {}
    material = floor.get("material") or {}
    subset = {
        "camera": doc["camera"],
        "background_linear_rgb": doc["background_linear_rgb"],
        # What reference.py reads of them: radiance (texture x base colour), files, the floor flag.
        "materials": [{"base_color_factor": m.get("base_color_factor"), "texture": m.get("texture")}
                      for m in doc["materials"]],
        "meshes": [{"file": m["file"], "material": m["material"], "is_floor": bool(m.get("is_floor"))}
                   for m in doc["meshes"]],
        "floor": {"mesh": floor.get("mesh"), "plane": floor.get("plane"), "ior": material.get("ior")},
    }
    environment = export.environment
    if environment is not None:
        # Only what the reference reads: the same map under another source name is the same.
        subset["environment"] = {k: v for k, v in environment.items() if k not in ("source", "mapping")}
    h = hashlib.sha256(json.dumps(subset, sort_keys=True).encode())
    files = sorted({m["file"] for m in doc["meshes"]} | {m["texture"] for m in doc["materials"] if m.get("texture")})
    if environment is not None and environment.get("type") == "envmap":
        files.append(environment["file"])
    for rel in files:
        h.update(rel.encode() + b"\0")
        h.update(hashlib.sha256((export.root / rel).read_bytes()).digest())
    return h.hexdigest()
