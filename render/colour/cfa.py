"""Bayer colour filter arrays: demosaicing a mosaic by colour-demosaicing's methods, with no
coloured border."""

from __future__ import annotations

import numba
import numpy as np

#: Demosaic methods of colour-demosaicing by name.
DEMOSAIC_METHODS = {"bilinear": "demosaicing_CFA_Bayer_bilinear",
                    "malvar2004": "demosaicing_CFA_Bayer_Malvar2004",
                    "menon2007": "demosaicing_CFA_Bayer_Menon2007"}

#: Rows and columns of mirrored mosaic added around the frame before demosaicing: an even
#: number keeps the Bayer phase, and 2 covers the 5x5 kernels of Malvar 2004.
_DEMOSAIC_PAD = 2


def check_demosaic_method(method: str) -> None:
    """Raise ValueError unless ``method`` is a key of :data:`DEMOSAIC_METHODS`."""
    if method not in DEMOSAIC_METHODS:
        raise ValueError(f"unknown demosaic method {method!r}; valid: {sorted(DEMOSAIC_METHODS)}")


def demosaic_cfa(cfa: np.ndarray, pattern: str, method: str = "bilinear") -> np.ndarray:
    """RGB (H, W, 3) float32 from a Bayer mosaic (H, W) by a colour-demosaicing method, with
    no coloured border.

    colour-demosaicing's bilinear method convolves the sampled planes with scipy's ``reflect``
    padding, which repeats the edge row and so shifts the Bayer phase there (a 1-px fringe);
    padding the mosaic first with numpy's ``reflect`` (edge not repeated, phase kept) and
    cropping gives every border pixel true neighbours.
    """
    # lazy: colour-demosaicing imports colour-science, about 0.6 s, only once a mosaic is made
    import colour_demosaicing as cd

    check_demosaic_method(method)
    p = _DEMOSAIC_PAD
    padded = np.pad(cfa, p, mode="reflect")
    if method == "malvar2004" and padded.ndim == 2 and _pattern_sites(pattern) is not None:
        return _malvar2004(padded.astype(np.float64), *_pattern_sites(pattern), p)
    rgb = getattr(cd, DEMOSAIC_METHODS[method])(padded, pattern)
    return np.clip(rgb[p:-p, p:-p], 0, None).astype(np.float32)


#: Malvar, He and Cutler 2004's 5x5 filters (docs/references.md), eighths: green at a red or
#: blue site; red (blue) at a green site in a red (blue) row; the same in a blue (red) row
#: (the transpose); red at a blue site and blue at a red one.
_MALVAR_GREEN = np.array([[0, 0, -1, 0, 0], [0, 0, 2, 0, 0], [-1, 2, 4, 2, -1], [0, 0, 2, 0, 0],
                          [0, 0, -1, 0, 0]]) / 8
_MALVAR_ROW = np.array([[0, 0, 0.5, 0, 0], [0, -1, 0, -1, 0], [-1, 4, 5, 4, -1], [0, -1, 0, -1, 0],
                        [0, 0, 0.5, 0, 0]]) / 8
_MALVAR_DIAGONAL = np.array([[0, 0, -1.5, 0, 0], [0, 2, 0, 2, 0], [-1.5, 0, 6, 0, -1.5],
                             [0, 2, 0, 2, 0], [0, 0, -1.5, 0, 0]]) / 8


def _pattern_sites(pattern: str):
    """(row, column) parities of the red and the blue site of a Bayer ``pattern`` (its four
    letters over a 2x2 cell in reading order), or None for another string."""
    if not isinstance(pattern, str) or sorted(pattern.upper()) != sorted("RGGB"):
        return None
    sites = {letter: (k // 2, k % 2) for k, letter in enumerate(pattern.upper()) if letter != "G"}
    return sites["R"], sites["B"]


def _taps(kernel: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row offsets, column offsets (int64) and weights (float64) of a 5x5 filter's non-zero
    taps, in reading order."""
    rows, cols = np.nonzero(kernel)
    return (rows - 2).astype(np.int64), (cols - 2).astype(np.int64), kernel[rows, cols].astype(float)


def _malvar2004(padded: np.ndarray, red, blue, p: int) -> np.ndarray:
    """colour-demosaicing's Malvar 2004 on the mirrored mosaic ``padded`` (float64), cropped
    by ``p``, clipped at 0, float32: each filter where it is used alone, with the sums of
    scipy.ndimage.convolve (from 0, taps in reading order; the filters are symmetric), so the
    same values bit for bit."""
    return _malvar_pass(padded, np.int64(red[0]), np.int64(red[1]), np.int64(blue[0]),
                        np.int64(blue[1]), p, _taps(_MALVAR_GREEN), _taps(_MALVAR_ROW),
                        _taps(_MALVAR_ROW.T), _taps(_MALVAR_DIAGONAL))


@numba.njit(cache=True, nogil=True, inline="always")
def _filtered(x, i, j, taps):
    dy, dx, weight = taps
    acc = 0.0
    for k in range(weight.shape[0]):
        acc += x[i + dy[k], j + dx[k]] * weight[k]
    return acc


@numba.njit(cache=True, nogil=True)
def _malvar_pass(x, red_row, red_col, blue_row, blue_col, p, green, row, column, diagonal):
    h, w = x.shape[0] - 2 * p, x.shape[1] - 2 * p
    out = np.empty((h, w, 3), dtype=np.float32)
    for i in range(h):
        for j in range(w):
            a, b = i + p, j + p
            pr, pc = a % 2, b % 2
            v = x[a, b]
            if pr == red_row and pc == red_col:
                r, g, bl = v, _filtered(x, a, b, green), _filtered(x, a, b, diagonal)
            elif pr == blue_row and pc == blue_col:
                r, g, bl = _filtered(x, a, b, diagonal), _filtered(x, a, b, green), v
            elif pr == red_row:  # green in a red row, below a blue column
                r, g, bl = _filtered(x, a, b, row), v, _filtered(x, a, b, column)
            else:  # green in a blue row
                r, g, bl = _filtered(x, a, b, column), v, _filtered(x, a, b, row)
            out[i, j, 0] = np.float32(r if not r < 0 else 0.0)
            out[i, j, 1] = np.float32(g if not g < 0 else 0.0)
            out[i, j, 2] = np.float32(bl if not bl < 0 else 0.0)
    return out
