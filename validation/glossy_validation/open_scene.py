"""CI's check of the environment term on an open scene (issue 20, docs/environment.md): in a
quick validation report of a glTF scene on its ground plane, the GGX cases at the listed
alphas must meet the fidelity target (floor FLIP within the reference's noise + 0.03) and the
energy target (floor light within 5% of the path tracer's in each third of the floor).

    python -m glossy_validation.open_scene REPORT.json [--alphas 0]

Exits 1, naming each miss, when a case misses; 2 when the report has no such case. The alphas
checked are those the term meets today (the note of issue 20 gives the rest): a change that
loses them fails CI.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

#: The validation's own targets (run.py): FLIP margin over the noise floor, energy tolerance.
FLIP_MARGIN = 0.03
ENERGY_TOLERANCE = 0.05


def misses(report: dict, alphas: list[float]) -> tuple[list[str], int]:
    """The misses of the open-scene GGX cases at `alphas`, and how many cases were checked."""
    limit = report["noise_floor"]["flip_floor"] + FLIP_MARGIN
    found = 0
    out = []
    for case in report["cases"]:
        if case["scene"] == "cathedral" or case["mode"] != "ggx":
            continue
        if not any(abs(case["ggx_alpha"] - a) < 1e-9 for a in alphas):
            continue
        found += 1
        name = f"{case['view']} GGX {case['ggx_alpha']:g}"
        if case["flip_floor"] > limit:
            out.append(f"{name}: floor FLIP {case['flip_floor']:.4f} > noise + {FLIP_MARGIN} = {limit:.4f}")
        thirds = case["floor_luminance_ratio_thirds"]
        if any(abs(t - 1.0) > ENERGY_TOLERANCE for t in thirds):
            shown = " / ".join(f"{t:.3f}" for t in thirds)
            out.append(f"{name}: floor light / reference by third {shown}, not within {ENERGY_TOLERANCE:.0%}")
    return out, found


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m glossy_validation.open_scene", description=__doc__.splitlines()[0])
    ap.add_argument("report", type=Path)
    ap.add_argument("--alphas", type=lambda s: [float(x) for x in s.split(",")], default=[0.0])
    args = ap.parse_args(argv)
    report = json.loads(args.report.read_text())
    found_misses, found = misses(report, args.alphas)
    if found == 0:
        print(f"open-scene check: no glTF GGX case at alphas {args.alphas} in {args.report}", file=sys.stderr)
        return 2
    for m in found_misses:
        print(f"open-scene check: {m}", file=sys.stderr)
    if found_misses:
        return 1
    print(f"open-scene check: {found} case(s) met fidelity and energy")
    return 0


if __name__ == "__main__":
    sys.exit(main())
