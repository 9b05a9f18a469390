"""Calibrating the peers the way the paper model is calibrated: a grid search on the `paper` view.

Each peer (`gauss-fullres`, `kawase-depth`, `accum-16`) has two knobs (docs/peers.md): its blur
size, `--alpha-deg` (the lobe's screen radius is `tan(alpha) / 2 * focal_px`), and whether it
multiplies by the view ray's Fresnel factor, `--fresnel on|off`. For every GGX alpha of the run
the grid point with the lowest floor FLIP on `paper` wins (ties: the smaller blur, then Fresnel
on); the winners form a per-alpha table that every other view (held out) uses as it is.

A peer's picture does not depend on the GGX alpha it is compared with, so one render per grid
point serves every alpha: the grid costs `len(alpha_deg grid) x 2` renders per peer, however many
alphas the run has.

`fit_tan` summarises the table as `tan(alpha_deg) = s * (a / 0.05) ** q` (least squares in the
logs over the alphas whose best blur is > 0), for the report only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

ALPHA_REF = 0.05


@dataclass(frozen=True)
class GridPoint:
    alpha_deg: float
    fresnel: bool
    flip_floor: float


def select(points: list[GridPoint]) -> GridPoint:
    """The lowest floor FLIP; ties go to the smaller blur, then to Fresnel on."""
    if not points:
        raise ValueError("empty calibration grid")
    return min(points, key=lambda p: (p.flip_floor, p.alpha_deg, not p.fresnel))


@dataclass(frozen=True)
class PeerTable:
    """Calibrated `(alpha_deg, fresnel)` per GGX alpha for one peer."""

    peer: str
    best: dict[float, GridPoint]

    def params(self, ggx_alpha: float) -> dict:
        """The peer's flags for a GGX alpha of the table; between entries the blur is
        interpolated linearly in tan(alpha_deg), Fresnel is the nearer entry's."""
        if ggx_alpha in self.best:
            p = self.best[ggx_alpha]
            return {"alpha_deg": p.alpha_deg, "fresnel": p.fresnel}
        xs = sorted(self.best)
        if not xs:
            raise ValueError(f"{self.peer}: empty calibration table")
        if ggx_alpha <= xs[0] or ggx_alpha >= xs[-1]:
            p = self.best[xs[0] if ggx_alpha <= xs[0] else xs[-1]]
            return {"alpha_deg": p.alpha_deg, "fresnel": p.fresnel}
        hi = next(i for i, x in enumerate(xs) if x > ggx_alpha)
        a0, a1 = xs[hi - 1], xs[hi]
        t = (ggx_alpha - a0) / (a1 - a0)
        p0, p1 = self.best[a0], self.best[a1]
        tan = (1 - t) * math.tan(math.radians(p0.alpha_deg)) + t * math.tan(math.radians(p1.alpha_deg))
        return {"alpha_deg": math.degrees(math.atan(tan)), "fresnel": (p0 if t < 0.5 else p1).fresnel}


def fit_tan(best: dict[float, float]) -> dict | None:
    """`tan(alpha_deg) = s * (a / ALPHA_REF) ** q` through `{ggx_alpha: best alpha_deg}` (alphas
    and blurs > 0); None with fewer than one such point. One point: q = 1 (proportional)."""
    pts = [(a, math.tan(math.radians(d))) for a, d in sorted(best.items()) if a > 0 and d > 0]
    if not pts:
        return None
    if len(pts) == 1:
        a, t = pts[0]
        return {"s": t / (a / ALPHA_REF), "q": 1.0, "alpha_ref": ALPHA_REF,
                "formula": "tan(alpha_deg) = s * (a / alpha_ref) ** q"}
    xs = [math.log(a / ALPHA_REF) for a, _ in pts]
    ys = [math.log(t) for _, t in pts]
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    q = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx if sxx > 0 else 0.0
    return {"s": math.exp(my - q * mx), "q": q, "alpha_ref": ALPHA_REF,
            "formula": "tan(alpha_deg) = s * (a / alpha_ref) ** q"}
