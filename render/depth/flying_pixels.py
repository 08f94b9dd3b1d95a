"""Flying (mixed) pixels of a time-of-flight camera at depth edges."""

from __future__ import annotations

import numba
import numpy as np

from render.depth.state import DepthState


def flying_pixels(state: DepthState, rng: np.random.Generator, jump_m: float = 0.05,
                  probability: float = 0.5) -> None:
    """Stage: a time-of-flight pixel straddling a depth edge integrates light from both
    surfaces and reports a depth between them. With ``probability`` (assumption), an edge pixel
    takes ``z + a (z_n - z)``, ``a`` uniform in (0, 1), ``z_n`` the neighbour across the
    largest jump (4-neighbourhood) larger than ``jump_m`` (assumption)."""
    z = np.ascontiguousarray(state.depth)
    h, w = z.shape
    pick = rng.random((h, w), dtype=np.float32)  # the reference's two draws, in its order
    alpha = rng.random((h, w), dtype=np.float32)
    state.depth = _mixed(z, pick, alpha, np.float32(jump_m), np.float32(probability))


def flying_pixels_reference(state: DepthState, rng: np.random.Generator, jump_m: float = 0.05,
                            probability: float = 0.5) -> None:
    """:func:`flying_pixels` in numpy alone (the reference the compiled pass is tested
    against; the same draws and depth bit for bit)."""
    z = state.depth
    h, w = z.shape
    padded = np.pad(z, 1, mode="edge")
    neighbours = np.stack([padded[:-2, 1:-1], padded[2:, 1:-1], padded[1:-1, :-2],
                           padded[1:-1, 2:]])
    valid_n = neighbours > 0
    jump = np.where(valid_n, np.abs(neighbours - z), np.float32(0))
    best = np.argmax(jump, axis=0)
    z_n = np.take_along_axis(neighbours, best[None], axis=0)[0]
    edge = (z > 0) & (np.max(jump, axis=0) > jump_m)
    pick = edge & (rng.random((h, w), dtype=np.float32) < probability)
    alpha = rng.random((h, w), dtype=np.float32)
    state.depth = np.where(pick, z + alpha * (z_n - z), z).astype(np.float32)


@numba.njit(cache=True, nogil=True)
def _mixed(z, pick, alpha, jump_m, probability):
    """Per pixel: the neighbour (above, below, left, right; the pixel itself past the border)
    across the largest jump, the first of equal ones, and the mixed depth where that jump
    exceeds ``jump_m`` and ``pick`` < ``probability`` (as :func:`flying_pixels_reference`)."""
    h, w = z.shape
    out = np.empty((h, w), dtype=np.float32)
    for i in range(h):
        for j in range(w):
            c = z[i, j]
            up, down = z[max(i - 1, 0), j], z[min(i + 1, h - 1), j]
            left, right = z[i, max(j - 1, 0)], z[i, min(j + 1, w - 1)]
            best, far = np.float32(0), up
            for n in (up, down, left, right):
                jump = abs(n - c) if n > 0 else np.float32(0)
                if jump > best:
                    best, far = jump, n
            if c > 0 and best > jump_m and pick[i, j] < probability:
                out[i, j] = c + alpha[i, j] * (far - c)
            else:
                out[i, j] = c
    return out
