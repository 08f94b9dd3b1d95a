"""Albedo to spectral reflectance to camera response, as a 3D look-up table.

Spectral recovery (Mallett and Yuksel 2019 by default, through colour-science) runs once per
grid colour when the reflectance table is built; the table is cached on disk. A camera and
illuminant then turn it into an RGB table with one matrix product, and frames are looked up by
trilinear interpolation: never a recovery per pixel per frame.
"""

from __future__ import annotations

import hashlib
import io
import logging
import os
from functools import lru_cache
from pathlib import Path

import numba
import numpy as np

from render.colour.spectra import WAVELENGTHS, camera_response
from sim.cache import cached

log = logging.getLogger(__name__)

#: Grid points per axis of the albedo table (17^3 = 4913 colours, about 1 s to build with
#: Mallett 2019 at 0.14 ms per colour, docs/references.md).
GRID = 17


def cache_dir() -> Path:
    """Where derived files are cached: $YCBGAP_CACHE_DIR, else $XDG_CACHE_HOME/ycbgap, else
    ~/.cache/ycbgap."""
    if os.environ.get("YCBGAP_CACHE_DIR"):
        return Path(os.environ["YCBGAP_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "ycbgap"


def _recover(srgb: np.ndarray, method: str) -> np.ndarray:
    """Reflectances (N, L) of sRGB-encoded albedos (N, 3) in [0, 1]."""
    import colour  # lazy: colour-science takes about 0.6 s to import

    linear = colour.cctf_decoding(srgb, function="sRGB")
    if method == "Mallett 2019":
        recover = colour.recovery.RGB_to_sd_Mallett2019
        out = [np.asarray(recover(rgb)[WAVELENGTHS]) for rgb in linear]
    elif method in ("Otsu 2018", "Meng 2015", "Jakob 2019", "Smits 1999"):
        xyz = colour.sRGB_to_XYZ(srgb)
        out = [np.asarray(colour.XYZ_to_sd(v, method=method)[WAVELENGTHS]) for v in xyz]
    else:
        raise ValueError(f"unknown recovery method {method!r}; valid: 'Mallett 2019', "
                         "'Otsu 2018', 'Meng 2015', 'Jakob 2019', 'Smits 1999'")
    return np.clip(np.asarray(out, dtype=np.float32), 0, 1)


@lru_cache(maxsize=4)
def reflectance_table(method: str = "Mallett 2019", grid: int = GRID) -> np.ndarray:
    """Reflectance of every grid albedo, (grid, grid, grid, L) float32, cached on disk.

    The cache key hashes the method, the grid, the wavelengths and colour-science's version;
    the entry is checksummed (:func:`sim.cache.cached`: a damaged one is rebuilt).
    """
    import colour  # lazy: colour-science takes about 0.6 s to import

    key = hashlib.sha256(
        f"{method}|{grid}|{WAVELENGTHS.tolist()}|{colour.__version__}".encode()).hexdigest()[:16]
    shape = (grid, grid, grid, len(WAVELENGTHS))

    def decode(payload: bytes) -> np.ndarray:
        table = np.load(io.BytesIO(payload), allow_pickle=False)
        if table.shape != shape:
            raise ValueError(f"shape {table.shape}, expected {shape}")
        return table

    def build() -> np.ndarray:
        log.info("building the %d^3 reflectance table (%s)", grid, method)
        axis = np.linspace(0.0, 1.0, grid)
        srgb = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)
        return _recover(srgb, method).reshape(shape)

    def encode(table: np.ndarray) -> bytes:
        buffer = io.BytesIO()
        np.save(buffer, table, allow_pickle=False)
        return buffer.getvalue()

    return cached(cache_dir() / f"reflectance_lut_{key}.npy", decode, build, encode)


@lru_cache(maxsize=32)
def response_table(illuminant_name: str, camera: str, method: str = "Mallett 2019",
                   grid: int = GRID) -> np.ndarray:
    """Raw camera RGB of every grid albedo under an illuminant, (grid, grid, grid, 3) float32."""
    table = reflectance_table(method, grid)
    return camera_response(table, illuminant_name, camera).astype(np.float32)


@lru_cache(maxsize=8)
def _code_weights(grid: int) -> tuple[np.ndarray, np.ndarray]:
    """Per uint8 code: the grid cell below it and the fractional position in that cell,
    measured in linear light. Mallett 2019 recovery is linear in linear RGB, so weights in
    linear light make trilinear interpolation of its tables exact between grid points."""
    codes = np.arange(256) / 255.0
    nodes = np.linspace(0.0, 1.0, grid)
    decode = lambda x: np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)  # noqa: E731
    i0 = np.minimum((codes * (grid - 1)).astype(np.int32), grid - 2)
    lo, hi = decode(nodes[i0]), decode(nodes[i0 + 1])
    t = ((decode(codes) - lo) / (hi - lo)).astype(np.float32)
    return i0, t


#: sRGB code (0..255) to linear value, float32 (IEC 61966-2-1).
_DECODE = np.where(np.arange(256) / 255 <= 0.04045, np.arange(256) / 255 / 12.92,
                   ((np.arange(256) / 255 + 0.055) / 1.055) ** 2.4).astype(np.float32)


@lru_cache(maxsize=32)
def linear_form(illuminant_name: str, camera: str, method: str = "Mallett 2019",
                grid: int = GRID) -> np.ndarray | None:
    """The response table's exact linear form, if it has one: a (3, 3) matrix M with
    ``raw = linear_rgb @ M`` at every grid point to 1e-5 (Mallett 2019 recovers reflectance as
    a linear combination of three basis spectra, so its tables are linear in linear RGB), else
    None. Looking up through it is exact and costs one 3x3 product per pixel."""
    table = response_table(illuminant_name, camera, method, grid).reshape(-1, 3).astype(float)
    srgb = np.linspace(0.0, 1.0, grid)
    axis = np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)
    nodes = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)
    matrix, *_ = np.linalg.lstsq(nodes, table, rcond=None)
    if np.max(np.abs(nodes @ matrix - table)) > 1e-5:
        return None
    return matrix.astype(np.float32)


def lookup_response(albedo: np.ndarray, illuminant_name: str, camera: str,
                    method: str = "Mallett 2019", grid: int = GRID) -> np.ndarray:
    """Raw camera RGB (..., 3) float32 of uint8 sRGB albedos (..., 3) under an illuminant:
    through the table's exact linear form when it has one, else trilinear interpolation."""
    matrix = linear_form(illuminant_name, camera, method, grid)
    if matrix is None:
        return lookup(response_table(illuminant_name, camera, method, grid), albedo)
    albedo = np.asarray(albedo)
    if albedo.dtype != np.uint8 or albedo.shape[-1] != 3:
        raise ValueError(f"albedo must be (..., 3) uint8, got {albedo.dtype} {albedo.shape}")
    flat = np.ascontiguousarray(albedo).reshape(-1, 3)
    return _decoded_times_matrix(flat, _DECODE, matrix).reshape(albedo.shape)


def times_matrix(rgb: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """``rgb @ matrix`` for (..., 3) pixels and a (3, 3) matrix, summed in one fixed order.

    BLAS picks its kernel by the arrays' memory alignment, and kernels round differently
    (fused multiply-add or not), so ``@`` gave pixels that differed in the last bit from run to
    run, and a pixel at a rounding boundary a code apart: the bytes of a dataset must not.
    Each output is ``(r * m[0] + g * m[1]) + b * m[2]`` in ``rgb``'s precision, products and
    sums each rounded (compiled for float32 pixels, without fused multiply-adds).
    """
    m = np.asarray(matrix, dtype=rgb.dtype)
    if rgb.dtype == np.float32 and m.shape == (3, 3) and rgb.shape[-1:] == (3,):
        flat = np.ascontiguousarray(rgb).reshape(-1, 3)
        return _times_matrix(flat, np.ascontiguousarray(m)).reshape(rgb.shape)
    out = rgb[..., 0:1] * m[0]
    out += rgb[..., 1:2] * m[1]
    out += rgb[..., 2:3] * m[2]
    return out


@numba.njit(cache=True, nogil=True)
def _times_matrix(rgb, m):
    """(N, 3) float32 ``rgb`` times (3, 3) ``m`` in :func:`times_matrix`'s order."""
    out = np.empty(rgb.shape, dtype=np.float32)
    for p in range(rgb.shape[0]):
        r, g, b = rgb[p, 0], rgb[p, 1], rgb[p, 2]
        for k in range(3):
            out[p, k] = r * m[0, k] + g * m[1, k] + b * m[2, k]
    return out


@numba.njit(cache=True, nogil=True)
def _decoded_times_matrix(codes, decode, m):
    """(N, 3) uint8 ``codes`` decoded by the table ``decode`` (256,) float32, times (3, 3)
    float32 ``m`` in :func:`times_matrix`'s order."""
    out = np.empty(codes.shape, dtype=np.float32)
    for p in range(codes.shape[0]):
        r, g, b = decode[codes[p, 0]], decode[codes[p, 1]], decode[codes[p, 2]]
        for k in range(3):
            out[p, k] = r * m[0, k] + g * m[1, k] + b * m[2, k]
    return out


def lookup(table: np.ndarray, albedo: np.ndarray) -> np.ndarray:
    """Trilinear interpolation of a (G, G, G, C) table at uint8 sRGB albedos (weights in linear
    light, see :func:`_code_weights`).

    Parameters
    ----------
    table : (G, G, G, C) float32
    albedo : (..., 3) uint8

    Returns
    -------
    (..., C) float32
    """
    albedo = np.asarray(albedo)
    if albedo.dtype != np.uint8 or albedo.shape[-1] != 3:
        raise ValueError(f"albedo must be (..., 3) uint8, got {albedo.dtype} {albedo.shape}")
    g = table.shape[0]
    cell, frac = _code_weights(g)
    codes = albedo.reshape(-1, 3)
    i0 = cell[codes]
    t = frac[codes]
    flat = table.reshape(-1, table.shape[-1])
    base = (i0[:, 0] * g + i0[:, 1]) * g + i0[:, 2]
    out = np.zeros((codes.shape[0], table.shape[-1]), dtype=np.float32)
    for dr in (0, 1):
        wr = t[:, 0] if dr else 1 - t[:, 0]
        for dg in (0, 1):
            wg = wr * (t[:, 1] if dg else 1 - t[:, 1])
            for db in (0, 1):
                w = wg * (t[:, 2] if db else 1 - t[:, 2])
                out += flat[base + (dr * g + dg) * g + db] * w[:, None]
    return out.reshape(albedo.shape[:-1] + (table.shape[-1],))
