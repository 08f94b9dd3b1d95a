"""What the colour stages read and write: the working image of a colour chain."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from render.colour.cfa import demosaic_cfa
from render.colour.lut import lookup_response
from render.colour.spectra import camera_response
from render.colour.srgb import srgb_encode


@dataclass
class ColourState:
    """Working state of a colour chain.

    Attributes
    ----------
    albedo : (H, W, 3) uint8
        Surface colour, sRGB-encoded (as stored in textures): read as the colour of a
        reflectance under D65, recovered spectrally by the look-up table.
    shading : (H, W) float32
        Irradiance relative to the light's full level (1 = a surface facing the light fully).
    reflectance : (H, W, L) float32, optional
        Known spectral reflectances (e.g. a ColorChecker), used instead of recovering them.
    illuminant, camera, recovery : str
        Set by the ``illuminant`` and ``camera_sensitivity`` stages; the defaults give the ideal
        render.
    """

    albedo: np.ndarray
    shading: np.ndarray
    reflectance: np.ndarray | None = None
    illuminant: str = "D65"
    camera: str = "srgb"
    recovery: str = "Mallett 2019"
    pattern: str = "RGGB"
    cfa: np.ndarray | None = None
    _linear: np.ndarray | None = field(default=None, repr=False)
    _encoded: np.ndarray | None = field(default=None, repr=False)
    final: np.ndarray | None = None

    def __post_init__(self) -> None:
        albedo = np.asarray(self.albedo)
        if albedo.ndim != 3 or albedo.shape[2] != 3 or albedo.dtype != np.uint8:
            raise ValueError(f"albedo must be (H, W, 3) uint8, got {albedo.dtype} {albedo.shape}")
        shading = np.asarray(self.shading, dtype=np.float32)
        if shading.shape != albedo.shape[:2]:
            raise ValueError(f"shading must have shape {albedo.shape[:2]}, got {shading.shape}")
        self.albedo, self.shading = albedo, shading

    @property
    def linear(self) -> np.ndarray:
        """(H, W, 3) float32 linear camera RGB (demosaiced bilinearly if still a mosaic)."""
        if self._linear is None:
            self._linear = self.spectral_response()
        if self.cfa is not None:
            self._linear = demosaic_cfa(self.cfa, self.pattern, "bilinear")
            self.cfa = None
        return self._linear

    @linear.setter
    def linear(self, value: np.ndarray) -> None:
        self._linear = np.asarray(value, dtype=np.float32)
        self.cfa = None

    def spectral_response(self) -> np.ndarray:
        """Linear camera RGB of the scene, (H, W, 3) float32: shading times the camera's
        response to the reflectance under the illuminant."""
        if self.reflectance is not None:
            raw = camera_response(self.reflectance, self.illuminant, self.camera)
        else:
            raw = lookup_response(self.albedo, self.illuminant, self.camera, self.recovery)
        return (raw * self.shading[..., None]).astype(np.float32, copy=False)

    @property
    def encoded(self) -> np.ndarray:
        """(H, W, 3) float32 sRGB-encoded image in [0, 1]."""
        if self._encoded is None:
            self._encoded = srgb_encode(self.linear)
        return self._encoded

    @encoded.setter
    def encoded(self, value: np.ndarray) -> None:
        self._encoded = np.clip(np.asarray(value, dtype=np.float32), 0, 1)

    def output(self) -> np.ndarray:
        """The final (H, W, 3) uint8 frame."""
        if self.final is None:
            self.final = np.rint(self.encoded * 255).astype(np.uint8)
        return self.final
