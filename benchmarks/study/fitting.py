"""The fixes of a study run, fitted on calibration data only: the in-scene calibration frames
(:mod:`benchmarks.study.calibration`), the calibration matrices and the augmentation's span
fitted on them, and their record in results.json."""

from __future__ import annotations

import numpy as np

from render.colour.srgb import srgb_encode
from render.sensors import get_sensor

from .assumptions import with_assumptions
from .calibration import (
    CCM_TARGETS,
    TARGET_LIGHTING,
    Calibration,
    cached_calibration,
    channel_shift,
    spectral_linearity,
    usable,
)
from .config import StudyConfig
from .fixes import ColourFix
from .frames import Job, release_renderer
from .keys import ccm_suffix, derived_seed


def calibration_job(config: StudyConfig, sensor: str, seed_index: int, light: str | None = None) -> Job:
    """The calibration frame's job: the scenario-2 scene of the first object at seed
    ``seed_index`` (its drop and its tripod's first view), through ``sensor`` under ``light``
    (default: the rig under :data:`benchmarks.study.calibration.TARGET_LIGHTING`, a Kinect
    under the lab's light), before the config's assumptions
    (:func:`benchmarks.study.assumptions.with_assumptions`)."""
    if light is None:
        light = TARGET_LIGHTING if sensor == "ycb_rig" else "lab"
    return Job("table", (config.objects[0],), derived_seed(config, 2, seed_index, 0), get_sensor(sensor), light, 1,
               fixes=(), background=config.background)


def calibrate(config: StudyConfig, root: str | None) -> Calibration:
    """One calibration frame per scenario-2 sensor and seed, and the rig's view of each under
    every light of :data:`benchmarks.study.calibration.CCM_TARGETS`
    (:mod:`benchmarks.study.calibration`), rendered here (a few frames) or read from the cache."""
    def frame(sensor: str, s: int, light: str | None = None) -> dict:
        return cached_calibration(with_assumptions(config, calibration_job(config, sensor, s, light)), root)

    frames, rig_views = {}, {}
    for s in range(config.seeds):
        rig_views.update({(s, light): frame("ycb_rig", s, light) for light in CCM_TARGETS})
        for sensor in config.s2_sensors:
            frames[(sensor, s)] = (frame(sensor, s), rig_views[(s, TARGET_LIGHTING)])
    release_renderer()
    return Calibration(frames, rig_views)


def fit_fixes(config: StudyConfig, calibration: Calibration) -> dict[str, ColourFix]:
    """Every fix fitted on calibration data only: calibration matrices map each Kinect's view
    of the in-scene chart onto the rig's under each target light, per seed (names
    ``ccm_cheung@kinect_v1/0/lab`` and so on, :func:`benchmarks.study.keys.ccm_suffix`), in
    linear RGB, on the patches seen in both views; the augmentation's span covers the shift
    measured on every calibration frame (against the rig under
    :data:`benchmarks.study.calibration.TARGET_LIGHTING`, the light of its training views)."""
    plain = [n for n in config.fixes if not n.startswith("ccm_") and n != "augmentation"]
    fixes = {name: ColourFix(name).fit() for name in plain}
    fixes.setdefault("none", ColourFix("none").fit())
    shifts = []
    for (sensor, s), (source, target) in calibration.frames.items():
        for light in CCM_TARGETS:
            rig = calibration.target(sensor, s, light)
            seen = usable(source, rig)
            # The patches' linear means, encoded for ColourFix (which decodes them again).
            charts = {"chart_source": srgb_encode(source["linear"][seen]).astype(float),
                      "chart_target": srgb_encode(rig["linear"][seen]).astype(float)}
            for name in (f for f in config.fixes if f.startswith("ccm_")):
                fixes[f"{name}@{ccm_suffix(sensor, s, light)}"] = ColourFix(name).fit(**charts)
        shifts.append(channel_shift(source["linear"], target["linear"]))
    if "augmentation" in config.fixes:
        fixes["augmentation"] = ColourFix("augmentation").fit(shifts=shifts)
    return fixes


def calibration_record(config: StudyConfig, calibration: Calibration, fixes: dict[str, ColourFix]) -> dict:
    """The calibration section of results.json (:meth:`Calibration.summary`) with the fitted
    matrices (by target light, then fix), the augmentation's span and the spectral linearity
    per sensor."""
    fits = {key: {light: {name.split("@")[0]: np.asarray(fix.matrix_).round(6).tolist()
                          for name, fix in fixes.items() if name.endswith(f"@{ccm_suffix(*key, light)}")}
                  for light in CCM_TARGETS}
            for key in calibration.frames}
    record = calibration.summary(fits)
    if "augmentation" in fixes:
        record["augmentation_span"] = fixes["augmentation"].span_
    rig = with_assumptions(config, calibration_job(config, "ycb_rig", 0)).sensor
    record["spectral_linearity"] = {
        sensor: spectral_linearity(with_assumptions(config, calibration_job(config, sensor, 0)).sensor, rig)
        for sensor in config.s2_sensors}
    return record
