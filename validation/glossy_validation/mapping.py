"""The mapping from a GGX roughness alpha to glossy's floor parameters (alpha_deg, fade_rate).

glossy's model (docs/model.md) has two knobs: the maximal microfacet deviation `alpha_deg` and the
fade rate `k` of `B = exp(-k r/d)`, with `r/d` proportional to `tan(alpha)`. The blur kernel itself
is fixed (4x4 at a quarter of the resolution), so only the product `k tan(alpha)` changes the
picture; the mapping fixes `alpha_deg` physically and calibrates `k`:

    alpha_deg(a) = degrees(atan(a))                 (a > 0; 0 for a smooth floor)
    fade_rate(a) = k0 * (a / 0.05) ** p             (0 for a smooth floor)

`atan(a)` is the median microfacet deviation of GGX: its slope distribution gives
P(tan theta_m < a) = 1/2. `k0` and `p` are fitted (least squares in log k) to the best fade rate per
GGX alpha found by a grid search on the `paper` view only; every other view is held out.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

#: GGX alpha at which `k0` is the fade rate.
ALPHA_REF = 0.05


@dataclass(frozen=True)
class Mapping:
    """Calibrated constants of `fade_rate(a) = k0 (a / ALPHA_REF) ** p`."""

    k0: float
    p: float

    def params(self, ggx_alpha: float) -> tuple[float, float]:
        """glossy's (alpha_deg, fade_rate) for a GGX alpha; (0, 0) for a smooth floor."""
        if ggx_alpha <= 0.0:
            return 0.0, 0.0
        alpha_deg = math.degrees(math.atan(ggx_alpha))
        fade = self.k0 * (ggx_alpha / ALPHA_REF) ** self.p
        return alpha_deg, max(fade, 0.0)

    def to_json(self) -> dict:
        return {
            **asdict(self),
            "alpha_ref": ALPHA_REF,
            "formula": "alpha_deg = degrees(atan(a)); fade_rate = k0 * (a / alpha_ref) ** p",
        }


def fit(best: dict[float, float]) -> Mapping:
    """Fits `k0`, `p` to the best fade rate per GGX alpha (`{alpha: fade_rate}`, alpha > 0).

    Least squares of `log k = log k0 + p log(a / ALPHA_REF)`; fade rates of 0 (no fade wins) are
    held at a small positive value so the log exists. One alpha: `p = 0`, `k0` = its rate.
    """
    pts = [(a, max(k, 0.5)) for a, k in sorted(best.items()) if a > 0]
    if not pts:
        raise ValueError("no GGX alpha > 0 to calibrate on")
    if len(pts) == 1:
        return Mapping(k0=pts[0][1], p=0.0)
    xs = [math.log(a / ALPHA_REF) for a, _ in pts]
    ys = [math.log(k) for _, k in pts]
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    p = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx if sxx > 0 else 0.0
    k0 = math.exp(my - p * mx)
    return Mapping(k0=k0, p=p)
