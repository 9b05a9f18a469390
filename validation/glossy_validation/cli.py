"""Command line of `scripts/validate`.

argparse takes any argument that starts with `-` and is not a plain negative number (`-2.5`) for
an option, so `--eye -2.1,1.2,-2.5` would be refused ("expected one argument"). The values of the
coordinate options are therefore joined to their option (`--eye=-2.1,1.2,-2.5`) before parsing.
"""

from __future__ import annotations

import argparse
import os
from dataclasses import dataclass
from pathlib import Path

#: Options whose value is `x,y,z` and may start with a minus sign.
COORDINATE_OPTIONS = ("--eye", "--target")


def join_coordinate_values(argv: list[str]) -> list[str]:
    """`--eye -1,2,3` becomes `--eye=-1,2,3` (also for --target); everything else is kept."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if a in COORDINATE_OPTIONS and i + 1 < len(argv) and _looks_like_vec3(argv[i + 1]):
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def _looks_like_vec3(s: str) -> bool:
    return s.count(",") == 2 and not s.startswith("--")


def parse_vec3(s: str) -> tuple[float, float, float]:
    """`x,y,z` as three finite floats (argparse `type`)."""
    parts = s.split(",")
    try:
        if len(parts) != 3:
            raise ValueError
        v = tuple(float(x) for x in parts)
        if any(x != x or x in (float("inf"), float("-inf")) for x in v):
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(f"`{s}` is not x,y,z (three numbers)") from None
    return v  # type: ignore[return-value]


@dataclass
class Args:
    """Parsed and checked arguments."""

    quick: bool
    eye: str | None
    target: str | None
    scene: Path | None
    out: Path
    glossy: Path
    cache: Path | None
    spp: int | None
    pareto: bool | None
    bench_frames: int
    references_only: bool = False
    jobs: int = 2
    render_jobs: int = 1
    #: glossy's --environment and --environment-rotation-deg, passed to every export and render.
    environment: str | None = None
    environment_rotation_deg: float | None = None


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="scripts/validate",
        description="Measure glossy's reflection modes against Mitsuba 3 references with FLIP.",
    )
    ap.add_argument("--quick", action="store_true",
                    help="300x240, 24 spp, views paper+aisle, GGX 0/0.05/0.2 "
                         "(full: 640x512, 64 spp, 5 views, GGX 0/0.02/0.05/0.1/0.2/0.3)")
    ap.add_argument("--eye", type=parse_vec3, metavar="X,Y,Z",
                    help="validate this custom camera (with --target) besides paper; negative values need no `=`")
    ap.add_argument("--target", type=parse_vec3, metavar="X,Y,Z", help="the point the custom camera looks at")
    ap.add_argument("--scene", type=Path, metavar="FILE",
                    help="a .gltf/.glb scene: validate it on its auto floor (view `default`, or --eye/--target); "
                         "the peers and the paper model are still calibrated on the cathedral's `paper` view")
    ap.add_argument("--environment", metavar="FILE|studio|color:R,G,B|none", default=None,
                    help="the environment of glossy's renders and of the references (glossy's flag; "
                         "default: glossy's, studio for glTF scenes and none for the cathedral)")
    ap.add_argument("--environment-rotation-deg", type=float, default=None, metavar="D",
                    help="rotation of the environment about +Y (glossy's flag)")
    ap.add_argument("--out", type=Path, default=Path("validation-out"), help="output folder (report.json, report.md, pictures)")
    ap.add_argument("--glossy", type=Path, required=True, help="path to the glossy binary")
    ap.add_argument("--cache", type=Path, default=None, help="reference cache folder (default: OUT/../.validation-cache)")
    ap.add_argument("--spp", type=int, default=None, help="override the reference samples per pixel")
    ap.add_argument("--pareto", action=argparse.BooleanOptionalAction, default=None,
                    help="time every mode with `glossy bench` at 1280x1024 and write OUT/pareto.png, .csv, .md "
                         "(floor FLIP of the cases at GGX 0.05 and 0.1 against frame time); default: on for the full run, off with --quick")
    ap.add_argument("--bench-frames", type=int, default=10, help="measured frames per mode for --pareto (warm-up: 2)")
    ap.add_argument("--references-only", action="store_true",
                    help="export the views and render (or find) their references in the cache, then stop")
    ap.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1),
                    help="worker processes for FLIP (default: 2, or 1 on a one-core machine)")
    ap.add_argument("--render-jobs", type=int, default=1, help="`glossy render` processes at a time (default 1)")
    return ap


def parse(argv: list[str]) -> Args:
    """Parses `argv`; exits with status 2 and a message on bad arguments (argparse's way)."""
    ap = parser()
    ns = ap.parse_args(join_coordinate_values(list(argv)))
    if (ns.eye is None) != (ns.target is None):
        ap.error("--eye and --target go together")
    if ns.scene is not None:
        if ns.scene.suffix.lower() not in (".gltf", ".glb"):
            ap.error(f"--scene {ns.scene}: only .gltf and .glb files")
        if not ns.scene.is_file():
            ap.error(f"--scene {ns.scene}: no such file")
    if ns.spp is not None and ns.spp < 1:
        ap.error("--spp must be at least 1")
    if ns.bench_frames < 1:
        ap.error("--bench-frames must be at least 1")
    fmt = lambda v: None if v is None else ",".join(f"{x:.9g}" for x in v)  # noqa: E731
    return Args(quick=ns.quick, eye=fmt(ns.eye), target=fmt(ns.target), scene=ns.scene, out=ns.out,
                glossy=ns.glossy, cache=ns.cache, spp=ns.spp, pareto=ns.pareto, bench_frames=ns.bench_frames,
                references_only=ns.references_only, jobs=max(1, ns.jobs),
                render_jobs=max(1, ns.render_jobs), environment=ns.environment,
                environment_rotation_deg=ns.environment_rotation_deg)
