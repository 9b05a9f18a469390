"""FLIP between a reference and one of our renders, over the floor mask and the whole image.

Both images are 8-bit sRGB (ours as written by `glossy render`, the reference encoded from
Mitsuba's linear output, clipped to [0, 1]), so FLIP runs in LDR mode, which has no exposure to
choose: the settings are fixed (default 67 pixels per degree, no tone mapping). Arrays are passed,
not file paths.
"""

from __future__ import annotations

import numpy as np


def flip_map(reference: np.ndarray, test: np.ndarray) -> np.ndarray:
    """Per-pixel LDR FLIP error in [0, 1], HxW."""
    import flip_evaluator

    ref = np.ascontiguousarray(reference.astype(np.float32))
    tst = np.ascontiguousarray(test.astype(np.float32))
    if ref.shape != tst.shape:
        raise ValueError(f"image sizes differ: reference {ref.shape}, test {tst.shape}")
    err, _, _ = flip_evaluator.evaluate(ref, tst, "LDR", inputsRGB=True, applyMagma=False)
    err = np.asarray(err, dtype=np.float32)
    return err[..., 0] if err.ndim == 3 else err


def magma(err: np.ndarray) -> np.ndarray:
    """The error map in magma colours (sRGB in [0, 1], FLIP's convention) for pictures."""
    return _magma_lut(err)


# 16 control points of matplotlib's magma, interpolated linearly (sRGB, 0..1).
_MAGMA = np.array(
    [
        [0.001, 0.000, 0.014], [0.042, 0.028, 0.141], [0.123, 0.064, 0.308],
        [0.232, 0.059, 0.437], [0.331, 0.083, 0.479], [0.429, 0.117, 0.503],
        [0.529, 0.150, 0.507], [0.630, 0.180, 0.498], [0.733, 0.212, 0.474],
        [0.830, 0.255, 0.434], [0.910, 0.321, 0.383], [0.964, 0.416, 0.355],
        [0.989, 0.528, 0.379], [0.997, 0.645, 0.446], [0.993, 0.765, 0.540],
        [0.987, 0.991, 0.750],
    ],
    dtype=np.float32,
)


def _magma_lut(err: np.ndarray) -> np.ndarray:
    x = np.clip(err, 0.0, 1.0) * (len(_MAGMA) - 1)
    i = np.minimum(x.astype(np.int32), len(_MAGMA) - 2)
    t = (x - i)[..., None]
    return _MAGMA[i] * (1 - t) + _MAGMA[i + 1] * t


def mean_flip(err: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Mean error over the pixels where `mask` is true (all pixels without a mask)."""
    if mask is None:
        return float(err.mean())
    if mask.shape != err.shape:
        raise ValueError(f"mask {mask.shape} and error map {err.shape} differ in size")
    if not mask.any():
        raise ValueError("the floor mask is empty: the floor is not in view")
    return float(err[mask].mean())


def mean_luminance(srgb: np.ndarray, mask: np.ndarray) -> float:
    """Mean linear (Rec. 709) luminance of an sRGB image over `mask`."""
    lin = np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)
    y = lin @ np.array([0.2126, 0.7152, 0.0722], dtype=np.float32)
    return float(y[mask].mean())


def floor_mask(mask_srgb: np.ndarray) -> np.ndarray:
    """Boolean floor mask from glossy's `--debug-view stencil-mask` render (white on black)."""
    return mask_srgb.mean(axis=-1) > 0.5


def _linear_luminance(srgb: np.ndarray) -> np.ndarray:
    lin = np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)
    return lin @ np.array([0.2126, 0.7152, 0.0722], dtype=np.float32)


def row_thirds(mask: np.ndarray) -> list[np.ndarray]:
    """The mask split into its top, middle and bottom third of rows: the rows from the first to
    the last that hold a mask pixel, cut into three bands of (nearly) equal height (the first
    bands get the extra rows). Each band is the mask restricted to its rows."""
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        raise ValueError("the floor mask is empty: the floor is not in view")
    bands = []
    for part in np.array_split(np.arange(rows[0], rows[-1] + 1), 3):
        m = np.zeros_like(mask)
        if part.size:
            m[part] = mask[part]
        bands.append(m)
    return bands


def luminance_ratio(ours: np.ndarray, reference: np.ndarray, mask: np.ndarray) -> float | None:
    """Mean linear luminance of ours over the reference's, over `mask` (None where the mask is
    empty or the reference is black there)."""
    if not mask.any():
        return None
    ref = float(_linear_luminance(reference)[mask].mean())
    if ref <= 1e-9:
        return None
    return float(_linear_luminance(ours)[mask].mean()) / ref


def luminance_ratio_thirds(ours: np.ndarray, reference: np.ndarray, mask: np.ndarray) -> list[float | None]:
    """`luminance_ratio` in the top, middle and bottom third of the mask's rows."""
    return [luminance_ratio(ours, reference, m) for m in row_thirds(mask)]


#: Rows kept around the floor's row span when only the floor's FLIP is needed: more than the
#: support of FLIP's spatial filters at 67 pixels per degree (about 9 pixels), so the crop's new
#: borders do not reach the floor.
FLOOR_CROP_MARGIN = 16


def floor_flip(reference: np.ndarray, test: np.ndarray, mask: np.ndarray) -> float:
    """Mean FLIP over `mask`, computed on the rows of the mask's span (plus a margin) only."""
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        raise ValueError("the floor mask is empty: the floor is not in view")
    r0 = max(0, int(rows[0]) - FLOOR_CROP_MARGIN)
    r1 = min(mask.shape[0], int(rows[-1]) + 1 + FLOOR_CROP_MARGIN)
    err = flip_map(reference[r0:r1], test[r0:r1])
    return mean_flip(err, mask[r0:r1])
