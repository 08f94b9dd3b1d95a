"""Mask completion, step 10: silhouettes move from the depth edge to the colour edge."""

from __future__ import annotations

import numpy as np

from .boxes import object_slices

__all__ = ["refine_edges"]


def refine_edges(lab_img: np.ndarray, rgb: np.ndarray, p) -> None:
    """Move each mask's silhouette to the colour edge, in place.

    The depth edge of a structured-light sensor lies a few pixels off the colour edge: its
    correlation window and lateral noise spread a foreground object's depth over the
    background next to it, and its shadow takes depth from the object's own rim. Within
    ``mask_refine_px`` (at 640 px width) of its silhouette, a pixel belongs to the mask when
    its colour is nearer the mean colour of the mask's core nearby (pixels farther inside
    than that) than the mean colour of what lies outside nearby (pixels of no object
    farther outside), by at least ``mask_refine_margin`` (RGB units, 0-255); otherwise it
    keeps its label. Other objects' pixels are never taken.
    """
    from scipy import ndimage

    h, w = lab_img.shape
    r = int(round(p.mask_refine_px * w / 640.0))
    if r <= 0:
        return
    win = 4 * r + 1
    for k, sl in enumerate(object_slices(lab_img), start=1):  # one per object
        if sl is None:
            continue
        box = tuple(slice(max(a.start - 3 * r, 0), min(a.stop + 3 * r, n))
                    for a, n in zip(sl, (h, w), strict=True))
        lab = lab_img[box]
        mask = lab == k
        core = ndimage.binary_erosion(mask, iterations=r)
        grown = ndimage.binary_dilation(mask, iterations=r)
        out = ~grown & (lab == 0)
        band = grown & ~core & ((lab == 0) | mask)
        if not core.any() or not out.any() or not band.any():
            continue
        col = rgb[box][..., :3].astype(np.float32)
        r_b, c_b = np.nonzero(band)  # only the band's pixels can change
        d_in, d_out = _local_distances(col, (core, out), win, (r_b, c_b))
        take = d_in + p.mask_refine_margin < d_out
        drop = mask[r_b, c_b] & (d_out + p.mask_refine_margin < d_in)
        take &= lab[r_b, c_b] == 0
        lab[r_b[take], c_b[take]] = k
        lab[r_b[drop], c_b[drop]] = 0


def _local_distances(col: np.ndarray, sels, win: int, at=None) -> list[np.ndarray]:
    """For each (H, W) bool selection of ``sels``: the RGB distance of each pixel of ``col``
    (H, W, 3) from the mean colour of the selected pixels in the ``win``-square window
    around it (inf where the window holds none). One filter pass for all selections.

    ``at`` : optional (rows, cols) index arrays: the distances of those pixels only, (K,)
    each (the same values as the full (H, W) result there)."""
    from scipy import ndimage

    # channels first: the filter's lines run along contiguous memory (25% faster than
    # channels last; each line is filtered alone, so the sums are the same)
    chans = col.transpose(2, 0, 1)
    stack = np.stack([c for m in sels for c in (m, chans[0] * m, chans[1] * m, chans[2] * m)]
                     ).astype(np.float32)
    sums = ndimage.uniform_filter(stack, size=(1, win, win), mode="constant")
    if at is not None:
        sums, col = sums[:, at[0], at[1]].T, col[at]
    else:
        sums = sums.transpose(1, 2, 0)
    out = []
    for i in range(len(sels)):
        n, total = sums[..., 4 * i], sums[..., 4 * i + 1: 4 * i + 4]
        with np.errstate(invalid="ignore", divide="ignore"):
            d = np.sqrt(((col - total / n[..., None]) ** 2).sum(axis=-1))
        out.append(np.where(n > 1e-6, d, np.inf))
    return out
