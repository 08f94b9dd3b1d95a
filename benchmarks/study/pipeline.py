"""``run``: a whole study in memory (plan, calibrate, execute cached and in parallel, analyse,
the sample frames and the trained model); only the feature cache is written."""

from __future__ import annotations

import contextlib
import time
from pathlib import Path

from tqdm import tqdm

from benchmarks.dataset.backends import ray_session
from recognition import FeatureExtractor, NoveltyRule, RecognitionModel
from recognition.classifiers import train_classifier
from render.sensors import get_sensor
from render.views import render_frame
from sim.versions import versions

from .analysis import analyse
from .classes import check_classes
from .config import StudyConfig
from .fitting import calibration_record
from .frames import Job, _catalogue, cameras_for, release_renderer, render_size, renderer_for, settled_scene
from .keys import Phase
from .planning import plan
from .pool import execute_plans
from .results import StudyResults
from .samples import samples, trainable

_POSITIONS: dict[str, int] = {}


def _bar(desc: str, total: int, unit: str = "scene"):
    position = _POSITIONS.setdefault(desc, len(_POSITIONS))
    return tqdm(total=total, desc=f"{desc:<10}", unit=unit, position=position, dynamic_ncols=True)


def sample_frames(config: StudyConfig, root: str | None) -> dict:
    """One rendered view of the first object per sensor, for the side-by-side figure."""
    catalogue = _catalogue(root)
    frames = {}
    for sensor in ("ycb_rig", *config.s2_sensors):
        kind, light = ("turntable", "studio") if sensor == "ycb_rig" else ("table", "lab")
        job = Job(kind, (config.objects[0],), config.seed, get_sensor(sensor), light, 1,
                  cameras=config.s1_cameras[:1], background=config.background)
        k = render_size(job.sensor)
        renderer = renderer_for(settled_scene(job, root), catalogue, light)
        frames[sensor] = render_frame(renderer, cameras_for(job)[0].pose, job.sensor, seed=job.seed,
                                      rgb_intrinsics=k)
    release_renderer()
    return frames


MESH_NAMES = {"standin": "stand-in", "ycb": "YCB google_16k", "ycb_poisson": "YCB poisson",
              "ycb_tsdf": "YCB tsdf"}


def class_sources(config: StudyConfig, root: str | None) -> dict:
    """Per class: where its mesh comes from and its mass, flagged when estimated."""
    catalogue = _catalogue(root)
    out = {}
    for key in config.objects:
        asset = catalogue.asset(key)
        out[key] = {"mesh": MESH_NAMES.get(asset.source, asset.source),
                    "mass_kg": round(asset.mass_kg(), 4), "mass_estimated": asset.mass_estimated}
    return out


def meshes_line(config: StudyConfig, root: str | None) -> str:
    """Where the meshes come from, naming the classes that fall back to stand-ins."""
    if not root:
        return "built-in procedural stand-ins"
    catalogue = _catalogue(root)
    standins = [k for k in config.objects if catalogue.asset(k).source == "standin"]
    if not standins:
        return "YCB google_16k from " + root
    return (f"YCB google_16k from {root}; procedural stand-ins for {', '.join(standins)} "
            "(no mesh of them there)")


def study_model(config: StudyConfig, phases: dict[Phase, list[dict]]) -> RecognitionModel:
    """The main classifier trained on every scenario-1 sample (shape + visual, no colour fix),
    with its feature extractor and novelty rule, for ``ycbgap recognize --model``."""
    name = "network" if "network" in config.classifiers else config.classifiers[0]
    train = trainable(samples(phases[Phase("scenario1")]))[0].valid()
    classifier = train_classifier(name, train.X, train.y, random_state=config.seed)
    metadata = {"trained_on": "ycbgap study, scenario 1 (YCB rig)", "samples": int(len(train.y)),
                "seed": config.seed, "quick": config.quick}
    return RecognitionModel(classifier, FeatureExtractor(random_state=config.seed), name=name,
                            metadata=metadata, novelty=NoveltyRule().fit(train.X))


def run(config: StudyConfig, ycb_root: str | Path | None = None, progress: bool = True,
        ray: str | None = None) -> StudyResults:
    """Run the whole study in memory: every job (rendered, or read from the feature cache),
    the analysis, the sample frames and the trained model; write nothing else.

    Parameters
    ----------
    config : StudyConfig
        What to run (:func:`benchmarks.study.quick`, :func:`benchmarks.study.full`).
    ycb_root : str or Path, optional
        The YCB object set's folder (default: the built-in procedural stand-ins).
    progress : bool
        Show progress bars (tqdm, on stderr).
    ray : str, optional
        Run the scene bundles as Ray tasks on the cluster at this address (``"auto"``,
        ``"ray://host:10001"``, or ``"local"``: a local instance of ``config.workers`` CPUs);
        None: ``config.workers`` local processes. The results are the same either way.

    Raises
    ------
    ValueError
        Before any work, for classes the catalogue lacks or multi-object scenes larger than the
        lab table holds (:func:`benchmarks.study.classes.check_classes`).
    """
    return run_studies([config], ycb_root, progress, ray)[0]


def run_studies(configs: list[StudyConfig], ycb_root: str | Path | None = None, progress: bool = True,
                ray: str | None = None) -> list[StudyResults]:
    """:func:`run` of several configurations side by side (a sweep's studies): each is planned
    and calibrated, then every job of all of them runs as one set of scene bundles
    (:func:`benchmarks.study.pool.execute_plans`: a scene the studies share renders once),
    with the first configuration's ``workers``; each is then analysed on its own. Each
    result is what :func:`run` of its configuration gives; its ``render_and_features_s``
    timing is the shared run's."""
    root = None if ycb_root is None else str(Path(ycb_root).resolve())
    for config in configs:
        check_classes(config, root)  # before any work: what the catalogue and the table allow
    # A cluster that cannot be reached (or ray missing) fails before the calibration's renders.
    with contextlib.nullcontext() if ray is None else ray_session(ray, configs[0].workers):
        return _run_studies(configs, root, progress, ray)


def _run_studies(configs: list[StudyConfig], root: str | None, progress: bool, ray: str | None
                 ) -> list[StudyResults]:
    """:func:`run_studies` once the classes are checked and the cluster (if any) is reached."""
    start = time.perf_counter()
    timings: list[dict[str, float]] = [{} for _ in configs]

    plans = []
    for config, t in zip(configs, timings, strict=True):
        step = time.perf_counter()
        plans.append(plan(config, root))
        t["plan_s"] = _since(step)
        step = time.perf_counter()
        _ = plans[-1].fixes  # the in-scene calibration frames, rendered (or read) before every other job
        t["calibration_s"] = _since(step)
    costs: list[dict[str, float]] = [{} for _ in configs]
    step = time.perf_counter()
    every_phases = execute_plans(plans, root, configs[0].workers, _bar if progress else None, costs, ray)
    shared = _since(step)
    return [_analysed(config, the_plan, phases, root, progress, dict(t, render_and_features_s=shared), cost, start)
            for config, the_plan, phases, t, cost in zip(configs, plans, every_phases, timings, costs, strict=True)]


def _analysed(config: StudyConfig, the_plan, phases: dict[Phase, list[dict]], root: str | None, progress: bool,
              timings: dict[str, float], costs: dict[str, float], start: float) -> StudyResults:
    """One study's results from its executed jobs: the analysis, the calibration record, the
    sample frames and the trained model, each step's seconds added to ``timings``."""
    step = time.perf_counter()
    analysis = analyse(config, phases, (lambda d, n: _bar(d, n, "fit")) if progress else None)
    timings["classifiers_s"] = _since(step)
    analysis["calibration"] = calibration_record(config, the_plan.calibration, the_plan.fixes)
    step = time.perf_counter()
    frames = sample_frames(config, root)
    timings["sample_frames_s"] = _since(step)
    step = time.perf_counter()
    model = study_model(config, phases)
    timings["model_s"] = _since(step)
    meta = {"meshes": meshes_line(config, root), "classes": class_sources(config, root),
            "versions": versions(), "ycb_root": root}
    return StudyResults(config=config, analysis=analysis, phases=phases,
                        calibration_frames=the_plan.calibration.frames, sample_frames=frames, model=model,
                        meta=meta, timings=timings, section_costs=costs, elapsed_s=time.perf_counter() - start)


def _since(step: float) -> float:
    """Seconds since ``step`` (``time.perf_counter()``), to a tenth."""
    return round(time.perf_counter() - step, 1)
