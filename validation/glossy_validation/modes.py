"""The reflection modes the validation measures and the `glossy render` flags of each.

Report names (`mode` of a case):

- `ggx`: glossy's physically based model (`--mode glossy --model ggx --roughness A --ior N`);
- `mirror-fresnel`: a sharp full-resolution mirror times the exact Fresnel of the view ray;
- `mirror`: the plain mirror (everything reflected at 100%);
- `glossy-64`, `glossy-128`, `glossy-analytic`: the paper's 2004 method (`--model paper`), with
  the GGX mapping of mapping.py (`--alpha-deg`, `--fade-rate`);
- the peers `gauss-fullres`, `kawase-depth`, `accum-16`: blur size from `--alpha-deg`, Fresnel
  `--fresnel on|off`, both calibrated per GGX alpha (calibration.py).
"""

from __future__ import annotations

import re
import subprocess
from dataclasses import dataclass

GGX = "ggx"
MIRROR = "mirror"
MIRROR_FRESNEL = "mirror-fresnel"
PAPER_MODES = ["glossy-64", "glossy-128", "glossy-analytic"]
PEER_MODES = ["gauss-fullres", "kawase-depth", "accum-16"]
#: Report order.
ALL_MODES = [GGX, MIRROR_FRESNEL, MIRROR, *PAPER_MODES, *PEER_MODES]
#: Modes whose picture does not depend on the floor's roughness (one render per view).
ROUGHNESS_FREE = {MIRROR, MIRROR_FRESNEL}


@dataclass(frozen=True)
class Capabilities:
    """What this `glossy` binary's `render` knows (read from its --help)."""

    modes: frozenset[str]
    has_model: bool
    bench_modes: frozenset[str]
    #: `--reflection-scale` exists (the paper model's buffer scale; ggx may or may not use it).
    has_reflection_scale: bool = False
    #: `--metallic` exists (ggx; a glTF floor's own metallicFactor is its default).
    has_metallic: bool = False

    @staticmethod
    def from_help(render_help: str, bench_help: str = "") -> "Capabilities":
        """Parses `glossy render --help` (and `glossy bench --help`)."""
        has_model = bool(re.search(r"--model\b", render_help))
        modes = {MIRROR, *PAPER_MODES}
        if has_model and re.search(r"\bggx\b", render_help):
            modes.add(GGX)
        for m in (MIRROR_FRESNEL, *PEER_MODES):
            if re.search(rf"(?<![\w-]){re.escape(m)}(?![\w-])", render_help):
                modes.add(m)
        bench = {m for m in ALL_MODES if re.search(rf"(?<![\w-]){re.escape(m)}(?![\w-])", bench_help)}
        return Capabilities(frozenset(modes), has_model, frozenset(bench),
                            bool(re.search(r"--reflection-scale\b", render_help)),
                            bool(re.search(r"--metallic\b", render_help)))

    @staticmethod
    def probe(binary: str) -> "Capabilities":
        def help_of(cmd: str) -> str:
            p = subprocess.run([binary, cmd, "--help"], capture_output=True, text=True)
            return p.stdout + p.stderr

        return Capabilities.from_help(help_of("render"), help_of("bench"))


def fmt(x: float) -> str:
    return f"{x:.6g}"


def flags(mode: str, params: dict, caps: Capabilities) -> list[str]:
    """`glossy render` (and `glossy bench`) material flags of `mode` with `params`:

    - ggx: `roughness`, `ior`, optional `reflection_scale`;
    - paper modes: `alpha_deg`, `fade_rate`, optional `reflection_scale`;
    - peers: `alpha_deg`, `fresnel` (bool);
    - mirror, mirror-fresnel: none.
    """
    model = lambda name: ["--model", name] if caps.has_model else []  # noqa: E731
    scale = ["--reflection-scale", fmt(params["reflection_scale"])] if params.get("reflection_scale") else []
    if mode == MIRROR:
        return ["--mode", "mirror"]
    if mode == MIRROR_FRESNEL:
        return ["--mode", "mirror-fresnel", *(["--ior", fmt(params["ior"])] if "ior" in params else [])]
    if mode == GGX:
        # The reference is a dielectric: a glTF floor's own metallicFactor must not apply.
        metal = ["--metallic", "0"] if caps.has_metallic else []
        return ["--mode", "glossy", *model("ggx"), "--roughness", fmt(params["roughness"]),
                "--ior", fmt(params.get("ior", 1.5)), *metal, *scale]
    if mode in PAPER_MODES:
        paper = ["--alpha-deg", fmt(params["alpha_deg"]), "--fade-rate", fmt(params["fade_rate"])]
        if mode == "glossy-analytic":
            att = ["--attenuation", "analytic"]
        else:
            att = ["--attenuation", "planes", "--planes", mode.split("-")[1]]
        return ["--mode", "glossy", *model("paper"), *att, *paper, *scale]
    if mode in PEER_MODES:
        # Fresnel is on by default: only `off` is spelled out.
        return ["--mode", mode, "--alpha-deg", fmt(params["alpha_deg"]),
                *([] if params.get("fresnel", True) else ["--fresnel", "off"])]
    raise ValueError(f"unknown mode {mode!r}")


def bench_flags(mode: str, params: dict, caps: Capabilities) -> dict[str, str]:
    """The material flags of `flags` as {flag: value}, without `--mode`, `--model`,
    `--attenuation`, `--planes` (which each of `glossy bench --modes` sets itself)."""
    f = flags(mode, params, caps)
    out = {}
    for i in range(0, len(f), 2):
        if f[i] not in ("--mode", "--model", "--attenuation", "--planes"):
            out[f[i]] = f[i + 1]
    return out


#: The flags each mode's picture depends on (absent: the CLI's default).
SENSITIVE = {
    MIRROR: set(),
    MIRROR_FRESNEL: {"--ior"},
    GGX: {"--roughness", "--ior", "--metallic", "--reflection-scale"},
    **{m: {"--alpha-deg", "--fade-rate", "--fresnel", "--ior", "--reflection-scale"} for m in PAPER_MODES},
    **{m: {"--alpha-deg", "--fresnel", "--ior"} for m in PEER_MODES},
}


#: CLI defaults of flags that modes may spell out: a missing flag means this value.
DEFAULTS = {"--ior": "1.5", "--fresnel": "on"}


def merge_bench_groups(items: list[tuple[str, object, dict[str, str]]]) -> list[tuple[dict[str, str], list]]:
    """Groups `(mode, item, bench flags)` into as few `glossy bench` runs as the flags allow: an
    item joins the first group where every member, itself included, still gets exactly its own
    value (or the default) for each flag its mode depends on (SENSITIVE), and no mode twice."""
    groups: list[tuple[dict[str, str], list]] = []
    for mode, item, fl in items:
        for gflags, members in groups:
            if any(m == mode for m, _, _ in members):
                continue
            if any(k in gflags and gflags[k] != v for k, v in fl.items()):
                continue
            combined = {**gflags, **fl}
            if all(combined.get(k, DEFAULTS.get(k)) == mfl.get(k, DEFAULTS.get(k)) for m, _, mfl in [*members, (mode, item, fl)]
                   for k in SENSITIVE.get(m, set())):
                gflags.update(fl)
                members.append((mode, item, fl))
                break
        else:
            groups.append((dict(fl), [(mode, item, fl)]))
    return [(g, [it for _, it, _ in members]) for g, members in groups]


def params_key(params: dict) -> str:
    """A short, stable file-name part for a parameter set."""
    parts = []
    for k in sorted(params):
        v = params[k]
        if isinstance(v, bool):
            parts.append(f"{k[:3]}{int(v)}")
        else:
            parts.append(f"{k[:3]}{float(v):.5g}")
    return "-".join(parts) if parts else "plain"
