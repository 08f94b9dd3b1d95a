"""The masks' bounding boxes for mask completion's steps, without full-frame label scans.

``scipy.ndimage.find_objects`` reads every pixel of the (H, W) label image (0.65 ms at
640x480 on this machine), and each step of mask completion asked for it anew; the masks
cover a few percent of the frame. `object_slices` finds the rows and columns that hold
any label (two cheap reductions, 0.1 ms) and runs ``find_objects`` on that crop only: the
same slices, since no label lies outside it.
"""

from __future__ import annotations

import numpy as np

__all__ = ["labelled_box", "object_slices"]


def labelled_box(lab_img: np.ndarray) -> tuple[slice, slice] | None:
    """(rows, cols) slices of the smallest box holding every nonzero pixel, or None."""
    rows = np.flatnonzero(lab_img.any(axis=1))
    if not len(rows):
        return None
    r0, r1 = int(rows[0]), int(rows[-1]) + 1
    cols = np.flatnonzero(lab_img[r0:r1].any(axis=0))
    return slice(r0, r1), slice(int(cols[0]), int(cols[-1]) + 1)


def object_slices(lab_img: np.ndarray) -> list:
    """``scipy.ndimage.find_objects(lab_img)`` for a non-negative (H, W) int label image:
    one (rows, cols) slice pair per label 1..max (None where a label is absent)."""
    from scipy import ndimage

    box = labelled_box(lab_img)
    if box is None:
        return []
    r, c = box[0].start, box[1].start
    return [None if sl is None else
            (slice(sl[0].start + r, sl[0].stop + r), slice(sl[1].start + c, sl[1].stop + c))
            for sl in ndimage.find_objects(lab_img[box])]
