"""Sensor models as plain data: a depth camera, a colour camera, their extrinsic, and the
stage chains that turn an ideal render into what the device would have given.

Four sensors are registered by name in :data:`SENSORS` (``ycb_rig``, ``kinect_v1``,
``kinect_v2``, ``xtion``). Every stage of every chain can be switched by name with
:meth:`SensorConfig.switch`, so a study can turn one effect on alone or cumulatively.

Switch groups: ``geometry`` (``native_resolution``: the device's own depth camera and
resolution, else depth is rendered through the colour camera; ``registration_error``: the
device registers depth with a slightly wrong extrinsic), ``depth_stages`` (see
:mod:`render.depth.registry`) and ``colour_stages`` (see :mod:`render.colour.registry`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from render.colour.registry import COLOUR_STAGES
from render.depth.registry import DEPTH_STAGES
from render.depth.state import DepthDevice, DepthState
from render.intrinsics import as_intrinsics
from render.stages import StageConfig, check_stage_params, run_chain, set_enabled, set_params, stage_parameters
from sim.camera import Intrinsics

_IDENTITY = ((1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0))


def _translation(x: float, y: float = 0.0, z: float = 0.0) -> tuple[tuple[float, ...], ...]:
    return ((1.0, 0.0, 0.0, x), (0.0, 1.0, 0.0, y), (0.0, 0.0, 1.0, z), (0.0, 0.0, 0.0, 1.0))


@dataclass(frozen=True)
class SensorConfig:
    """A depth + colour device and its stage chains (plain data, JSON round-trip).

    Attributes
    ----------
    name : str
    depth_intrinsics, rgb_intrinsics : Intrinsics
    depth_from_rgb : 4x4 nested tuple
        Pose of the depth camera in the colour camera's frame (metres, OpenCV axes): the rig's
        camera pose is the colour camera's, the depth camera sits at ``depth_from_rgb``.
    device : DepthDevice
    geometry, depth_stages, colour_stages : tuple of StageConfig
    depth_scale : float
        BOP depth unit in millimetres per stored integer (1.0: millimetres).
    """

    name: str
    depth_intrinsics: Intrinsics
    rgb_intrinsics: Intrinsics
    depth_from_rgb: tuple[tuple[float, ...], ...] = _IDENTITY
    device: DepthDevice = field(default_factory=DepthDevice)
    geometry: tuple[StageConfig, ...] = ()
    depth_stages: tuple[StageConfig, ...] = ()
    colour_stages: tuple[StageConfig, ...] = ()
    depth_scale: float = 1.0

    def __post_init__(self) -> None:
        pose = np.asarray(self.depth_from_rgb, dtype=float)
        if pose.shape != (4, 4):
            raise ValueError(f"SensorConfig.depth_from_rgb must be 4x4, got {pose.shape}")
        object.__setattr__(self, "depth_from_rgb", tuple(map(tuple, pose.tolist())))
        for group in ("geometry", "depth_stages", "colour_stages"):
            object.__setattr__(self, group, tuple(getattr(self, group)))
        for stage in self.depth_stages:
            if stage.name not in DEPTH_STAGES:
                raise ValueError(
                    f"unknown depth stage {stage.name!r}; valid: {sorted(DEPTH_STAGES)}")
        if not self.depth_scale > 0:
            raise ValueError(f"SensorConfig.depth_scale must be positive, got {self.depth_scale}")

    def stage_names(self) -> dict[str, list[str]]:
        """Names of the stages in each switch group."""
        return {g: [s.name for s in getattr(self, g)]
                for g in ("geometry", "depth_stages", "colour_stages")}

    def enabled(self, name: str) -> bool:
        """Whether stage ``name`` (any group) is switched on."""
        for group in ("geometry", "depth_stages", "colour_stages"):
            for stage in getattr(self, group):
                if stage.name == name:
                    return stage.enabled
        raise ValueError(f"unknown stage {name!r}; this sensor has {self.stage_names()}")

    def stage(self, name: str) -> StageConfig:
        """The StageConfig called ``name`` (any group)."""
        for group in ("geometry", "depth_stages", "colour_stages"):
            for stage in getattr(self, group):
                if stage.name == name:
                    return stage
        raise ValueError(f"unknown stage {name!r}; this sensor has {self.stage_names()}")

    def switch(self, **flags: bool) -> SensorConfig:
        """A copy with the named stages switched on (True) or off (False)."""
        remaining = dict(flags)
        changes: dict[str, Any] = {}
        for group in ("geometry", "depth_stages", "colour_stages"):
            names = {s.name for s in getattr(self, group)}
            mine = {k: v for k, v in remaining.items() if k in names}
            if mine:
                changes[group] = set_enabled(getattr(self, group), mine)
                for k in mine:
                    remaining.pop(k)
        if remaining:
            raise ValueError(f"unknown stage(s) {sorted(remaining)}; this sensor has "
                             f"{self.stage_names()}")
        return replace(self, **changes)

    def only(self, *names: str) -> SensorConfig:
        """A copy with exactly the named stages on and every other stage off."""
        every = [n for group in self.stage_names().values() for n in group]
        unknown = sorted(set(names) - set(every))
        if unknown:
            raise ValueError(f"unknown stage(s) {unknown}; this sensor has {self.stage_names()}")
        return self.switch(**{n: n in names for n in every})

    def with_params(self, stage: str, /, **params: Any) -> SensorConfig:
        """A copy with ``params`` merged into stage ``stage``.

        Raises
        ------
        ValueError
            For a stage this sensor lacks, a parameter the stage does not take (the valid
            names listed: :data:`STAGE_PARAMS`) or a value not of its form (non-finite).
        """
        if stage in STAGE_PARAMS:
            check_stage_params(stage, STAGE_PARAMS[stage], params)
        for group in ("geometry", "depth_stages", "colour_stages"):
            if stage in {s.name for s in getattr(self, group)}:
                return replace(self, **{group: set_params(getattr(self, group), stage, **params)})
        raise ValueError(f"unknown stage {stage!r}; this sensor has {self.stage_names()}")

    def switches(self) -> dict[str, bool]:
        """Every stage's enable flag, for frame metadata."""
        return {s.name: s.enabled for g in ("geometry", "depth_stages", "colour_stages")
                for s in getattr(self, g)}


#: The parameters of the geometry stages, which `render.views` reads rather than runs:
#: name to (default, None allowed), as :func:`render.stages.stage_parameters` gives them for
#: the stage functions.
GEOMETRY_PARAMS: dict[str, dict[str, tuple[Any, bool]]] = {
    "native_resolution": {},
    "registration_error": {"translation_m": ((0.0, 0.0, 0.0), False),
                           "rotation_deg": ((0.0, 0.0, 0.0), False)},
}
#: Every stage's parameters by stage name: the geometry stages' declared ones, and the
#: depth and colour stage functions' own keyword parameters (their signatures).
STAGE_PARAMS: dict[str, dict[str, tuple[Any, bool]]] = {
    **GEOMETRY_PARAMS,
    **{name: stage_parameters(fn) for name, fn in {**DEPTH_STAGES, **COLOUR_STAGES}.items()},
}


#: The sensor's effects, each a set of stages switched together (a sensor has a subset of
#: them): the depth camera's, then the colour camera's, one effect per concept so that a
#: study can attribute costs to exposure, white balance, colour correction and tone curve
#: separately (benchmarks.study.effects uses this table).
EFFECT_STAGES: dict[str, tuple[str, ...]] = {
    "depth_noise": ("lateral_jitter", "lateral_noise", "axial_noise", "tof_axial_noise",
                    "flying_pixels", "disparity_quantisation", "millimetre_output"),
    "ir_shadow_dropouts": ("ir_shadow", "range_dropout", "grazing_dropout", "dark_dropout",
                           "specular_dropout", "dot_pattern_filter", "correlation_window"),
    "resolution": ("native_resolution",),
    "registration": ("registration_error",),
    "illuminant_spectrum": ("illuminant",),
    "spectral_sensitivity": ("camera_sensitivity",),
    "exposure": ("exposure",),
    "white_balance": ("white_balance",),
    "colour_correction": ("colour_correction",),
    "tone_curve": ("tone_curve",),
    "noise_demosaic": ("vignetting", "mosaic", "sensor_noise", "demosaic"),
    "compression": ("jpeg",),
}


def with_effects(sensor: SensorConfig, effects) -> SensorConfig:
    """``sensor`` with only the stages of the named effects (keys of :data:`EFFECT_STAGES`)
    left as the device has them, every other stage off; no effects gives the ideal camera.
    A stage the device does not use (the Kinect v1's JPEG) stays off."""
    effects = tuple(effects)
    unknown = sorted(set(effects) - set(EFFECT_STAGES))
    if unknown:
        raise ValueError(f"unknown effect(s) {unknown}; valid effects: {list(EFFECT_STAGES)}")
    group = {stage: effect for effect, stages in EFFECT_STAGES.items() for stage in stages}
    flags = {}
    for names in sensor.stage_names().values():
        for name in names:
            if name not in group:
                raise ValueError(f"stage {name!r} of {sensor.name} belongs to no effect")
            flags[name] = sensor.enabled(name) and group[name] in effects
    return sensor.switch(**flags)


def simulate_depth(depth: np.ndarray, intrinsics: Intrinsics | np.ndarray, sensor: SensorConfig,
                   seed: int, *keys: int | str, ir_reflectance: np.ndarray | None = None,
                   specularity: np.ndarray | None = None,
                   projector_depth: np.ndarray | None = None,
                   timings: dict[str, float] | None = None,
                   clock: Callable[[], float] = time.perf_counter) -> np.ndarray:
    """Run a sensor's depth chain on an ideal depth image.

    Parameters
    ----------
    depth : (H, W) float, metres (0 = none)
        Ideal depth in the camera described by ``intrinsics``.
    intrinsics : Intrinsics or (3, 3) array
        The camera, or its 3x3 matrix ``K`` (pixels) for an image of ``depth``'s size
        (:func:`render.intrinsics.as_intrinsics`).
    sensor : SensorConfig
    seed : int
        Frame seed; ``keys`` (e.g. a view index) make further independent streams.
    ir_reflectance, specularity : (H, W) float in [0, 1], optional
        For the dark- and specular-surface dropouts (skipped without them).
    projector_depth : (H, W) float, metres, optional
        Depth rendered from the projector's pose, for the IR shadow (without it the shadow is
        found from ``depth`` alone).
    timings : dict, optional
        Filled with seconds per stage, measured by ``clock`` (wall-clock time by default; see
        :func:`render.stages.run_chain`).

    Returns
    -------
    (H, W) float32, metres, 0 = no data
    """
    depth = np.asarray(depth)
    if depth.ndim == 2:  # else DepthState names the shape
        intrinsics = as_intrinsics(intrinsics, depth.shape[1], depth.shape[0], "intrinsics")
    state = DepthState(depth=depth, intrinsics=intrinsics, device=sensor.device,
                       ir_reflectance=ir_reflectance, specularity=specularity,
                       projector_depth=projector_depth,
                       enabled_stages=frozenset(s.name for s in sensor.depth_stages if s.enabled))
    run_chain(sensor.depth_stages, DEPTH_STAGES, state, seed, *keys, "depth", timings=timings,
              clock=clock)
    return state.depth


def _stages(*specs: str | tuple[str, dict[str, Any]]) -> tuple[StageConfig, ...]:
    out = []
    for spec in specs:
        name, params = (spec, {}) if isinstance(spec, str) else spec
        out.append(StageConfig(name=name, params=dict(params)))
    return tuple(out)


#: Registration errors of factory-calibrated consumer devices: 2 mm and 0.2 degrees
#: (assumption: the order of published Kinect re-calibration corrections, not a measured value).
_REGISTRATION_ERROR = {"translation_m": [0.002, 0.001, 0.0], "rotation_deg": [0.0, 0.2, 0.0]}


#: Correlation window of the Kinect v1's block matcher, width x height, pixels (Konolige and
#: Mihelich, ROS wiki "Technical description of Kinect calibration": 9x9 or 9x7; 9x7 assumed).
#: Noise and dropouts correlated over it give the real frame's grain (docs/references.md: autocorrelation
#: of high-passed depth 0.75 / 0.41 / 0.19 at lags 1 / 3 / 5 px, runs of constant depth
#: 12.8 px, 9x9 plane residual 5.8-6.4 / 7.5-8.0 / 10.3-12.1 mm at 2 / 2.5 / 3 m): a synthetic
#: room registered to colour gives 0.77 / 0.44 / 0.18, 13.8 px and 5.3 / 7.3 / 10.2 mm
#: (tests/render/test_depth_realism.py); ``ycbgap realism --real shared/real/tum_fr1``'s
#: rendered room and table scenes 0.76 / 0.41 / 0.18, 12.8 px and 5.1 / 7.9 / 11.2 mm; the
#: same room with white noise 0.46 / 0.08 / 0.09 and 8.5 px.
_MATCHER_WINDOW = [9, 7]


#: Near-infrared reflectances between which a PrimeSense camera loses depth on dark surfaces:
#: all of it below ``full_below``, none above ``none_above`` (assumption: the thresholds are
#: not published; these are set so dark surfaces keep their depth as the real TUM fr1 frame
#: does, which is a tuning on that frame). The TUM frame keeps 97% of its depth where its
#: colour image's linear brightest channel is 0.02-0.05 (dark chair bases, desk legs,
#: shadowed floor: reflectances of a few percent) and 94% at 0.01-0.02, away from edges and
#: the border; NYU raw misses only 4% away from edges (docs/references.md). Black ink and
#: carbon-black plastic (about 0.5% in the near infrared,
#: ``render.views.near_infrared_reflectance``) still lose all of it
#: (``tests/realism/test_dark_surfaces.py``).
_DARK_DROPOUT = {"full_below": 0.005, "none_above": 0.02}


def _structured_light_stages(max_m: float) -> tuple[StageConfig, ...]:
    """Depth chain of a PrimeSense structured-light camera (Kinect v1, Xtion).

    IR shadow; Nguyen 2012 lateral and axial noise correlated over the matcher's window
    (:data:`_MATCHER_WINDOW`); no data nearer than 0.4 m (the 0.5 m working limit of docs/references.md,
    with room for noise; assumption) and a range that fades out from 3.5 m to ``max_m``
    (assumption: real frames keep 1.6-23% of their valid pixels beyond 4 m and the TUM frame
    reaches 7.3 m at its 99th percentile, docs/references.md; the Nguyen 2012 sigma extrapolated to 5 m,
    41 mm, agrees with the 4 cm of Khoshelham and Elberink 2012); grazing, dark and specular
    dropouts; the block matcher's window validity (:mod:`render.depth.block_matching`);
    1/8 px disparity steps; whole millimetres. Two stages stay in the chain, off: Handa's
    dot-pattern filter, whose agreement test drops both sides of every edge (real frames: a
    hole on the side away from the projector's shadow at only 1-26% of edges, docs/references.md), and
    Handa's 0.5 px jitter, which the Nguyen 2012 lateral sigma (0.8 px, the device's measured
    edge noise) already covers (both on would give 0.94 px).
    """
    window = {"window_px": list(_MATCHER_WINDOW)}
    stages = _stages(
        "ir_shadow", ("lateral_jitter", window), ("lateral_noise", window),
        ("axial_noise", window),
        ("range_dropout", {"min_m": 0.4, "max_m": max_m, "fade_from_m": 3.5, **window}),
        ("grazing_dropout", window), ("dark_dropout", dict(_DARK_DROPOUT)), "specular_dropout",
        ("correlation_window", window), "disparity_quantisation", "dot_pattern_filter",
        "millimetre_output")
    return set_enabled(stages, {"dot_pattern_filter": False, "lateral_jitter": False})


#: Focal length of the Kinect v1's 640x480 depth image, pixels: the Kinect for Windows SDK's
#: NUI_CAMERA_DEPTH_NOMINAL_FOCAL_LENGTH_IN_PIXELS, 285.63 at 320x240 (NuiImageCamera.h), a
#: 58.5 x 45.6 degree view (the SDK's nominal depth field of view); docs/references.md rounds
#: it to "about 580". It sets how much of a registered colour frame the depth covers (a wall
#: registered into the TUM fr1 colour camera leaves 13.6% of the frame empty, the real frame
#: 12.6%: ``tests/realism/test_registration_border.py``), and the quantisation constant
#: f b / s = 571.26 * 0.075 * 8 = 343 agrees with the real frames' C of 342 (TUM, SUN) to 351
#: (NYU raw) (docs/references.md).
KINECT_V1_DEPTH_FOCAL_PX = 571.26


def kinect_v1() -> SensorConfig:
    """Microsoft Kinect v1 (structured light).

    Depth 640x480 with the nominal focal length of the Kinect for Windows SDK
    (:data:`KINECT_V1_DEPTH_FOCAL_PX`), projector-camera baseline 0.075 m, disparity in 1/8 px
    (docs/references.md); principal point centred (assumption); depth chain
    :func:`_structured_light_stages`, registered to colour as the PS1080 does
    (:mod:`render.registration`). Colour 640x480 with f = 525 px (the common default
    calibration, e.g. of the TUM RGB-D benchmark; assumption) 0.025 m from the IR camera on
    the projector's side (assumption). Colour: a low-cost CMOS camera with centre-weighted
    automatic exposure and an automatic white balance that leaves a cast, its 640x480 stream
    binned from the sensor's 1280x1024 Bayer array, in an office under cool-white
    fluorescent light (FL2).
    """
    return SensorConfig(
        name="kinect_v1",
        depth_intrinsics=Intrinsics(640, 480, KINECT_V1_DEPTH_FOCAL_PX, KINECT_V1_DEPTH_FOCAL_PX,
                                    319.5, 239.5),
        rgb_intrinsics=Intrinsics(640, 480, 525.0, 525.0, 319.5, 239.5),
        depth_from_rgb=_translation(-0.025),
        device=DepthDevice(baseline_m=0.075, disparity_step_px=0.125, registration="ps1080",
                           disparity_focal_px=KINECT_V1_DEPTH_FOCAL_PX),
        geometry=_stages("native_resolution", ("registration_error", _REGISTRATION_ERROR)),
        depth_stages=_structured_light_stages(max_m=8.0),
        # Colour constants are assumptions (no published values for the device): a strong
        # vignetting of a cheap wide lens, the full well and read noise of a small-pixel CMOS
        # sensor; JPEG is off (the v1 streams uncompressed). Noise: each 640x480 pixel bins a
        # 2x2 quad of the 1280x1024 Bayer array (one red, two green, one blue site), so no
        # demosaic runs at this size (mosaic and demosaic stay available, off); blue, with
        # one site and the largest white-balance gain, is noisier than green (as noisy as red
        # under FL2, whose row of the colour matrix is the largest; the noisiest under warmer
        # light); the camera's scaler and noise reduction correlate the noise over 0.9 px,
        # the width that gives the lag-1 autocorrelation of high-passed flat regions of the
        # real TUM frame (0.64-0.73 per channel; 0.66 here). With these, a mid-grey flat
        # patch has the flat-region noise R/G/B 0.56/0.41/0.56 (8-bit sd), inside the real
        # 0.30-0.73 / 0.42-1.06 / 0.53-0.85 widened by 0.15 (docs/references.md).
        colour_stages=_stages(
            ("illuminant", {"name": "FL2"}), ("camera_sensitivity", {"name": "webcam_cmos"}),
            ("vignetting", {"strength": 0.35}), ("exposure", {"mode": "auto"}),
            "mosaic", ("sensor_noise", {"full_well_e": 4000.0, "read_noise_e": 8.0,
                                        "sites": [1, 2, 1], "correlation_px": 0.9}),
            ("white_balance", {"mode": "auto"}), ("demosaic", {"method": "bilinear"}),
            ("colour_correction", {"calibrated_under": "D65"}), "tone_curve",
            ("jpeg", {"quality": 90})),
        depth_scale=1.0,
    ).switch(jpeg=False, mosaic=False, demosaic=False)


def kinect_v2() -> SensorConfig:
    """Microsoft Kinect v2 (time of flight), the sensor the paper's own code read.

    Depth 512x424, colour 1920x1080 (docs/references.md); intrinsics are the typical factory values a
    device reports through libfreenect2 (depth f 365.456 px, c (254.878, 205.395); colour f
    1081.37 px, c (959.5, 539.5); per-device values differ, assumption); colour camera 0.052 m
    from the depth camera (assumption). Working range 0.5 to 4.5 m (Microsoft's specification),
    a hard cut as libfreenect2's default ``MaxDepth`` 4.5 m makes it. Noise correlated over 3x3
    pixels, the window of libfreenect2's joint bilateral filter (on by default; box weights
    assumed); registered to colour as libfreenect2's ``bigdepth`` (:mod:`render.registration`).
    Colour: automatic exposure and white balance, JPEG-compressed stream.
    """
    return SensorConfig(
        name="kinect_v2",
        depth_intrinsics=Intrinsics(512, 424, 365.456, 365.456, 254.878, 205.395),
        rgb_intrinsics=Intrinsics(1920, 1080, 1081.37, 1081.37, 959.5, 539.5),
        depth_from_rgb=_translation(-0.052),
        device=DepthDevice(baseline_m=0.0, disparity_step_px=0.0, registration="libfreenect2"),
        geometry=_stages("native_resolution", ("registration_error", _REGISTRATION_ERROR)),
        depth_stages=_stages(
            "flying_pixels", ("tof_axial_noise", {"window_px": 3}),
            ("range_dropout", {"min_m": 0.5, "max_m": 4.5}),
            "grazing_dropout", ("dark_dropout", {"full_below": 0.02, "none_above": 0.08}),
            "specular_dropout", "millimetre_output"),
        # Colour constants are assumptions (no published values for the device); the v2 colour
        # stream is JPEG-compressed on the device (quality assumed). The same camera
        # processing as the v1's (centre-weighted exposure, automatic white balance with a
        # cast, applied on the mosaic), demosaiced at full resolution.
        colour_stages=_stages(
            ("illuminant", {"name": "FL11"}), ("camera_sensitivity", {"name": "webcam_cmos"}),
            ("vignetting", {"strength": 0.25}), ("exposure", {"mode": "auto"}),
            "mosaic", ("sensor_noise", {"full_well_e": 6000.0, "read_noise_e": 6.0}),
            ("white_balance", {"mode": "auto"}), ("demosaic", {"method": "malvar2004"}),
            ("colour_correction", {"calibrated_under": "D65"}), "tone_curve",
            ("jpeg", {"quality": 85})),
        depth_scale=1.0,
    )


def ycb_rig() -> SensorConfig:
    """The YCB capture rig (scenario 1): a PrimeSense Carmine for depth and a well-calibrated
    high-resolution DSLR for colour, in even studio light.

    Colour 1280x1024, f 1081.15 px, c (621.34, 480.58) (YCB NP3 calibration, docs/references.md). Depth
    640x480 with OpenNI's default PrimeSense focal length 575.8 px (assumption), the same
    structured-light principle as the Kinect v1 (PrimeSense designed both) with half its axial
    noise (assumption: the rig works at short range with a quieter unit); depth stored in
    100-micrometre units (docs/references.md), so ``depth_scale`` 0.1. The DSLR is modelled by the Nikon
    D5100 sensitivities colour-science ships (stand-in for the rig's Canon, assumption), white
    balanced and colour corrected for the studio light, demosaiced by Malvar 2004 (Menon 2007
    is available but costs about as much as the whole ideal render at 640x480).
    """
    return SensorConfig(
        name="ycb_rig",
        depth_intrinsics=Intrinsics(640, 480, 575.8, 575.8, 319.5, 239.5),
        rgb_intrinsics=Intrinsics(1280, 1024, 1081.15, 1081.15, 621.34, 480.58),
        depth_from_rgb=_translation(-0.05),
        device=DepthDevice(baseline_m=0.075, disparity_step_px=0.125),
        geometry=_stages("native_resolution", ("registration_error", _REGISTRATION_ERROR)),
        depth_stages=_stages(
            "ir_shadow", ("lateral_jitter", {"sigma_px": 0.25}), ("axial_noise", {"scale": 0.5}),
            ("range_dropout", {"min_m": 0.35, "max_m": 3.5}), "grazing_dropout",
            # the Carmine is a PrimeSense camera: the same dark-surface thresholds as the
            # Kinect v1 and Xtion (see _DARK_DROPOUT)
            ("dark_dropout", dict(_DARK_DROPOUT)),
            "specular_dropout", "disparity_quantisation", "dot_pattern_filter"),
        # Colour constants are assumptions: a DSLR's large pixels (full well about 20 000 e-,
        # read noise about 3 e- at base ISO), mild vignetting, high-quality JPEG (the YCB images
        # are JPEG files, docs/references.md).
        colour_stages=_stages(
            ("illuminant", {"name": "D65"}), ("camera_sensitivity", {"name": "Nikon 5100 (NPL)"}),
            ("vignetting", {"strength": 0.05}), ("exposure", {"mode": "fixed", "gain": 1.0}),
            "mosaic", ("sensor_noise", {"full_well_e": 20000.0, "read_noise_e": 3.0}),
            ("white_balance", {"mode": "ideal"}), ("demosaic", {"method": "malvar2004"}),
            ("colour_correction", {"calibrated_under": "illuminant"}), "tone_curve",
            ("jpeg", {"quality": 95})),
        depth_scale=0.1,
    ).switch(registration_error=False)


#: YCB-Video's colour camera, 640x480 (Xiang et al. 2018, PoseCNN; published intrinsics).
_YCB_VIDEO_RGB = Intrinsics(640, 480, 1066.778, 1067.487, 312.9869, 241.3109)


#: YCB-Video's depth as its frames show it (docs/references.md, "YCB-Video's Xtion"): the
#: Xtion's depth camera and projector where they differ from the Kinect v1, measured or fitted
#: on ycbv_dev scene 000000 (YCB-Video video 0000).
#:
#: - ``disparity_step_px`` 0: no disparity steps survive. Every millimetre level between 0.5
#:   and 0.95 m is occupied, also within 12x12 windows (at 0.6-0.9 m, 1/8 px steps of a
#:   575.8 px, 0.075 m camera would occupy 38-82% of them); the values are whole millimetres (every
#:   depth a multiple of 10 units of 0.1 mm), which ``millimetre_output`` gives. Measured.
#: - ``projector_side`` ``"left"``: 99% of the edges with the background to the right of the
#:   foreground have a hole, as wide as a projector shadow; the Kinect v1's shadow falls on
#:   the other side. Measured.
#: - ``registration`` ``"openni2"``: the other side holds holes too (85% of edges, growing with
#:   the depth step), the strip only the colour camera sees left empty; the Kinect v1's
#:   registered frames fill it (``render.registration.ROW_SPAN_FILL``). Measured.
#: - ``ir_from_colour_x_m`` 0.045 and ``baseline_m`` 0.12: the colour camera 0.045 m from the IR
#:   camera on the projector's side, and the projector 0.12 m from it, give the holes' median
#:   widths (6 and 11 colour pixels at steps of 100-200 px per metre of baseline, the real
#:   frames' 6 and 11); the Kinect v1's 0.025 and 0.075 m give 4 and 9. Fitted: an effective
#:   geometry (what widens the real holes, a wider device or its matcher's edge handling, is
#:   not known). Nguyen 2012 noise, unchanged, then gives the real 9x9 plane residual at
#:   0.8-1.0 m (0.87 / 1.01 mm; real 0.91 / 1.00 mm).
XTION_DEPTH = {
    "baseline_m": 0.12,
    "disparity_step_px": 0.0,
    "registration": "openni2",
    "projector_side": "left",
    "ir_from_colour_x_m": 0.045,
}

#: YCB-Video's colour camera where it differs from the Kinect v1's model, fitted on ycbv_dev
#: scene 000000 (YCB-Video video 0000; docs/references.md, "YCB-Video's Xtion") with the
#: simulated frames of tests/realism/test_xtion_ycbv.py: tungsten light (``illuminant`` A)
#: under the automatic white balance leaves near-white surfaces at R/G 1.16, B/G 0.95 (real
#: 1.19 / 1.00); an exposure target of 0.36 clips 8.1% of the pixels (real 7.7%); a full well
#: of 500 electrons gives the flat-region noise R/G/B 2.4 / 2.4 / 5.6 (real 2.7 / 2.2 / 4.2; at
#: matched brightness, 120-230 of 255, the real frames are as noisy or noisier) and the
#: frame's chroma with it (22.2, real 22.0); noise correlated over 0.75 px gives the lag-1
#: autocorrelation of high-passed flat regions 0.54 / 0.55 / 0.52 (real 0.47-0.57).
XTION_COLOUR = {
    "illuminant": "A",
    "exposure_target": 0.36,
    "full_well_e": 500.0,
    "noise_correlation_px": 0.75,
}


def xtion() -> SensorConfig:
    """ASUS Xtion Pro Live (PrimeSense structured light), the camera of the YCB-Video dataset.

    Colour 640x480 with YCB-Video's published intrinsics (fx 1066.778, fy 1067.487, cx
    312.9869, cy 241.3109). Depth: the PrimeSense chain of :func:`_structured_light_stages`,
    depth camera 640x480 with OpenNI's PrimeSense default focal length 575.8 px (assumption,
    as :func:`ycb_rig`); stored as YCB-Video stores it, 10,000 units per metre
    (``depth_scale`` 0.1 mm), which holds at most 6.5535 m: the range ends at 6.5 m
    (assumption, the storage limit). Where YCB-Video's frames differ from the Kinect v1, the
    constants are :data:`XTION_DEPTH` and :data:`XTION_COLOUR`; everything else is the Kinect
    v1's.
    """
    d, c = XTION_DEPTH, XTION_COLOUR
    device = DepthDevice(baseline_m=d["baseline_m"], disparity_step_px=d["disparity_step_px"],
                         registration=d["registration"], projector_side=d["projector_side"])
    sensor = replace(kinect_v1(), name="xtion", rgb_intrinsics=_YCB_VIDEO_RGB,
                     depth_intrinsics=Intrinsics(640, 480, 575.8, 575.8, 319.5, 239.5),
                     depth_from_rgb=_translation(d["ir_from_colour_x_m"]), device=device,
                     depth_stages=_structured_light_stages(max_m=6.5), depth_scale=0.1)
    return (sensor.with_params("illuminant", name=c["illuminant"])
            .with_params("exposure", target=c["exposure_target"])
            .with_params("sensor_noise", full_well_e=c["full_well_e"],
                         correlation_px=c["noise_correlation_px"]))


SENSORS = {"ycb_rig": ycb_rig, "kinect_v1": kinect_v1, "kinect_v2": kinect_v2, "xtion": xtion}


def get_sensor(name: str | SensorConfig) -> SensorConfig:
    """The registered sensor called ``name`` (a SensorConfig passes through)."""
    if isinstance(name, SensorConfig):
        return name
    if name not in SENSORS:
        raise ValueError(f"unknown sensor {name!r}; valid sensors: {sorted(SENSORS)}")
    return SENSORS[name]()
