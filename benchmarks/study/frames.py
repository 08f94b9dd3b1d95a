"""Study data: scenes rendered through a sensor, segmented, and turned into features.

A :class:`Job` is one scene (one object on the turntable or the lab table, or a multi-object
drop) with its views, sensor and lighting. :func:`run_job` renders every view, runs the
paper's segmentation on it and extracts the 3 shape features once and the 12 visual features
under every colour fix; multi-object jobs score the segmentation against the ground-truth
masks instead. Results are cached on disk, keyed by a hash of everything that produced them.

A single-object job is cached in two layers. The views (:func:`cached_views`: the render,
the segmentation, the shape features, the object's colours and the visual features of the
fixes that read the image) are keyed by what changes the pixels and those fixes: the job
without its fitted fixes and augmentation. The job's result (:func:`cached_run`) adds the
features of the fixes fitted on the in-scene calibration frames (the calibration matrices,
which map the object's colours alone) and the augmented copies (the augmentation's fitted
span). A change that only moves the in-scene chart (a sweep's Kinect constant, the table's
colour) refits those fixes and recomputes their features from the cached views: the
turntable is not rendered again.
"""

from __future__ import annotations

import functools
import hashlib
import io
import json
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from recognition.colour import colour_features
from recognition.scoring import score_segmentation
from recognition.segmentation import SegmentationParams, segment
from recognition.shapes import fit_shapes
from render.lighting import get_lighting
from render.renderer import SceneRenderer
from render.scene import scene_from_settled
from render.sensors import SensorConfig
from render.views import render_frame
from sim import Catalogue, ObjectSpec, SceneSpec, TableSpec, TripodRig, TurntableRig, drop_scene
from sim.cache import cache_dir, cached, code_digest
from sim.compose import compose_scene, turntable_scene
from sim.scene import SettledScene
from sim.serialize import dumps, from_dict, to_dict
from sim.transforms import invert
from sim.versions import versions

from .fixes import ColourFix, augment_colours, image_statistics

#: Bump when the extraction changes, so old cache entries are not reused.
CACHE_VERSION = 1
#: Scenario-2 single objects stand on a lab table small enough for the tripod to see all of it.
LAB_TABLE = TableSpec(size_m=(0.8, 0.6), height_m=0.75)
#: Work-space boxes (camera-frame cubes, metres) around the known table centre: the paper's
#: prior knowledge of where the table is (Sec. III).
S1_BOX, S2_BOX = (0.5, 0.5, 0.5), (0.9, 0.9, 0.9)
BOX_CENTRE_WORLD = (0.0, 0.0, 0.1)
#: Colour images wider than this are rendered at this width (the intrinsics scaled): the
#: features need colours, not detail, and software rendering is the study's main cost.
MAX_RENDER_WIDTH = 640
#: At most this many of an object's colours feed k-means (a seeded subsample).
MAX_COLOURS = 1000
AUGMENT_COPIES = 4
#: Ground-truth objects with fewer visible pixels than this are not scored (out of view).
MIN_VISIBLE_PX = 300


@dataclass(frozen=True)
class Job:
    """One scene of the study and how it is seen.

    Attributes
    ----------
    kind : str
        ``"turntable"`` (one object, the YCB rig), ``"table"`` (one object dropped on the
        lab table), ``"upright"`` (one object standing in its scanned pose on the lab table,
        turned by a random angle, at a random spot) or ``"multi"`` (several objects standing
        apart on the lab table, for segmentation scores).
    keys : tuple of str
        Object classes of the scene.
    seed : int
        Scene seed: the drop, the tripod poses and the sensor noise derive from it.
    sensor : SensorConfig
        The device.
    lighting : str
        ``"studio"`` or ``"lab"``.
    views : int
        Tripod views (table and multi scenes) or turntable orientations per camera.
    cameras : tuple of int
        Turntable cameras (turntable scenes only).
    fixes : tuple of str
        Colour fixes whose visual features are extracted.
    augment : bool
        Also extract colour-augmented copies (training data), with the span of the fitted
        ``augmentation`` fix.
    background : str
        ``"room"`` or ``"void"`` around the table (sim.scene.SceneSpec.with_background).
    table : TableSpec or None
        The lab table of table, upright and multi scenes (None: :data:`LAB_TABLE`).
    tripod_distance_m : (2,) float or None
        Range of the tripod's distance to its aim point (None: the rig's default).
    """

    kind: str
    keys: tuple[str, ...]
    seed: int
    sensor: SensorConfig
    lighting: str
    views: int
    cameras: tuple[int, ...] = (2, 3)
    fixes: tuple[str, ...] = ("none",)
    augment: bool = False
    background: str = "room"
    table: TableSpec | None = None
    tripod_distance_m: tuple[float, float] | None = None


def job_digest(job: Job, root: str | None, fixes: dict[str, ColourFix]) -> str:
    """Hash of everything that determines a job's result."""
    used = fix_states(job, fixes)
    described = {k: v for k, v in to_dict(job).items()
                 if not (k in ("table", "tripod_distance_m") and v is None)}  # earlier entries stay valid
    payload = {"version": CACHE_VERSION, "job": described, "root": _root_state(root, job.keys),
               "fixes": used, "segmentation": SegmentationParams().to_dict(),
               "libraries": versions(("ycbgap", "numpy", "scikit-learn", "pybullet", "pyrender")),
               "code": _code()}
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()


def fix_states(job: Job, fixes: dict[str, ColourFix]) -> dict:
    """The fitted state of every fix ``job`` uses (its columns and, with ``augment``, the
    augmentation), by name: with the job, what decides its result."""
    return {name: _fix_state(fixes[name]) for name in job.fixes + (("augmentation",) if job.augment else ())}


def views_digest(job: Job, fixes: dict[str, ColourFix], root: str | None) -> str:
    """Hash of everything that determines a job's views (:func:`cached_views`): the job but
    its fitted fixes and augmentation, with the fixes that read the image
    (:func:`image_fixes`)."""
    described = {k: v for k, v in to_dict(job).items()
                 if k not in ("fixes", "augment") and not (k in ("table", "tripod_distance_m") and v is None)}
    payload = {"version": CACHE_VERSION, "job": described, "root": _root_state(root, job.keys),
               "fixes": [[name, _fix_state(fixes[name])] for name in image_fixes(job, fixes)],
               "segmentation": SegmentationParams().to_dict(),
               "libraries": versions(("ycbgap", "numpy", "scikit-learn", "pybullet", "pyrender")),
               "code": _code()}
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()


def image_fixes(job: Job, fixes: dict[str, ColourFix]) -> tuple[str, ...]:
    """The job's fixes that need nothing fitted on the calibration frames (they may read the
    image), whose features are extracted with the views; the others (the calibration
    matrices) map the object's colours alone, after the views."""
    return tuple(name for name in job.fixes if not calibrated(fixes[name]))


def calibrated(fix: ColourFix) -> bool:
    """Whether ``fix`` carries a matrix fitted on the in-scene calibration frames (then it maps
    an object's colours without reading the image, :func:`benchmarks.study.fixes._ccm`)."""
    return fix.matrix_ is not None


def _fix_state(fix: ColourFix) -> dict:
    matrix = None if fix.matrix_ is None else np.round(np.asarray(fix.matrix_), 10).tolist()
    state = {**fix.get_params(), "matrix": matrix}
    if getattr(fix, "span_", None) is not None:  # the augmentation's fitted span
        state["span"] = {k: fix.span_[k] for k in ("gain_sigma", "brightness_sigma")}
    return state


def _root_state(root: str | None, keys: tuple[str, ...]) -> dict:
    if root is None:
        return {}
    catalogue = _catalogue(root)
    out = {}
    for key in sorted(set(keys)):
        asset = catalogue.asset(key)
        stat = Path(asset.path).stat() if asset.path else None
        out[key] = [asset.source, asset.path, stat.st_size if stat else 0, stat.st_mtime_ns if stat else 0]
    return out


@functools.lru_cache(maxsize=1)
def _code() -> str:
    """Fingerprint of the code that makes features (sim, render, recognition, this module)."""
    return code_digest("sim", "render", "recognition") + hashlib.sha256(Path(__file__).read_bytes()).hexdigest()


@functools.lru_cache(maxsize=4)
def _catalogue(root: str | None) -> Catalogue:
    return Catalogue.from_root(root)


def cached_run(job: Job, root: str | None, fixes: dict[str, ColourFix]) -> dict:
    """:func:`run_job` through the on-disk cache."""
    digest = job_digest(job, root, fixes)
    return cached(cache_dir("study") / f"{digest}.npz", _decode, lambda: run_job(job, root, fixes),
                  _encode)


def cached_views(job: Job, root: str | None, fixes: dict[str, ColourFix]) -> list[dict]:
    """:func:`render_views` of a single-object job through the on-disk cache
    (``study-views/``), keyed by :func:`views_digest`."""
    digest = views_digest(job, fixes, root)
    return cached(cache_dir("study-views") / f"{digest}.npz", _decode_views,
                  lambda: render_views(job, root, fixes), _encode_views)


def _encode_views(views: list[dict]) -> bytes:
    """One npz of a job's views: per view its flag, shape features, image fixes' features and
    random state, and every view's colours concatenated (``counts`` splits them again)."""
    arrays = {"ok": np.array([v["ok"] for v in views], bool),
              "shape": np.stack([v["shape"] for v in views]),
              "visual": np.stack([v["visual"] for v in views]),
              "counts": np.array([len(v["colours"]) for v in views], np.int64),
              "colours": np.concatenate([v["colours"] for v in views]).astype(np.float32),
              "meta": np.array(json.dumps([v["rng"] for v in views]))}
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    return buffer.getvalue()


def _decode_views(payload: bytes) -> list[dict]:
    with np.load(io.BytesIO(payload), allow_pickle=False) as data:
        colours = np.split(data["colours"], np.cumsum(data["counts"])[:-1])
        states = json.loads(str(data["meta"]))
        return [{"ok": bool(ok), "shape": shape, "visual": visual, "colours": c, "rng": state}
                for ok, shape, visual, c, state in zip(data["ok"], data["shape"], data["visual"], colours,
                                                       states, strict=True)]


def _encode(result: dict) -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, **_pack(result))
    return buffer.getvalue()


def _decode(payload: bytes) -> dict:
    with np.load(io.BytesIO(payload), allow_pickle=False) as data:
        return _unpack(data)


def _pack(result: dict) -> dict:
    out = {k: v for k, v in result.items() if isinstance(v, np.ndarray)}
    out["meta"] = np.array(json.dumps({k: v for k, v in result.items() if not isinstance(v, np.ndarray)}))
    return out


def _unpack(data) -> dict:
    out = {k: data[k] for k in data.files if k != "meta"}
    out.update(json.loads(str(data["meta"])))
    return out


def scene_spec(job: Job, catalogue: Catalogue) -> SceneSpec:
    """The scene a job renders."""
    return _bare_scene_spec(job, catalogue).with_background(job.background)


def _bare_scene_spec(job: Job, catalogue: Catalogue) -> SceneSpec:
    if job.kind == "turntable":
        return turntable_scene(job.keys[0], job.seed)
    table = LAB_TABLE if job.table is None else job.table
    if job.kind == "table":
        return SceneSpec((ObjectSpec(job.keys[0]),), seed=job.seed, table=table)
    if job.kind == "upright":
        return SceneSpec((ObjectSpec(job.keys[0]),), seed=job.seed, table=table, placement="arranged")
    if job.kind == "multi":
        return compose_scene(catalogue, len(job.keys), job.seed, names=list(job.keys), table=table,
                             placement="arranged")
    raise ValueError(f"Job.kind must be 'turntable', 'table', 'upright' or 'multi', got {job.kind!r}")


def cameras_for(job: Job):
    """The views of a job: turntable cameras, or tripod placements drawn from its seed."""
    if job.kind == "turntable":
        return TurntableRig().views(job.cameras, job.views)
    rig = TripodRig() if job.tripod_distance_m is None else TripodRig(distance_range_m=tuple(job.tripod_distance_m))
    return rig.views(job.views, np.random.default_rng([job.seed, 0x7A1]))


def render_size(sensor: SensorConfig):
    """Colour intrinsics the study renders at (at most :data:`MAX_RENDER_WIDTH` wide)."""
    k = sensor.rgb_intrinsics
    if k.width <= MAX_RENDER_WIDTH:
        return k
    return k.scaled(MAX_RENDER_WIDTH, int(round(k.height * MAX_RENDER_WIDTH / k.width)))


def settled_scene(job: Job, root: str | None):
    """The job's scene at rest, from the on-disk cache when the same scene was dropped before
    (the effects analysis sees each scene through many sensors)."""
    catalogue = _catalogue(root)
    spec = scene_spec(job, catalogue)
    key = {"spec": to_dict(spec), "root": _root_state(root, job.keys), "version": CACHE_VERSION,
           "pybullet": versions(("pybullet",)), "code": code_digest("sim")}
    digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()
    return cached(cache_dir("scenes") / f"{digest}.json",
                  lambda payload: from_dict(SettledScene, json.loads(payload)),
                  lambda: drop_scene(spec, catalogue), lambda settled: dumps(settled).encode())


_LIVE: dict = {}  # this process's one renderer and its scene key
#: Rendered passes each worker keeps for the views of its current scene (bytes): a table
#: scene's bundle (:func:`scene_key`) sees about 30 distinct views (10 tripod placements
#: through three colour cameras) at about 10 MB of passes each.
KEPT_PASS_BYTES = 768 * 2**20


def renderer_for(settled, catalogue: Catalogue, lighting: str) -> SceneRenderer:
    """A renderer of ``settled`` under ``lighting``, keeping its passes
    (:meth:`render.renderer.SceneRenderer.keep_passes`).

    Renderers draw on the process's shared context (:func:`render.renderer.shared_context`),
    and the last one is kept and reused when the next job shows the same scene, switching
    only the lights (the viewport follows each view): the effects analysis renders each scene
    through many sensors, and uploading meshes and textures again costs more than a frame,
    as rendering the same view again costs more than the sensor's chains.
    """
    key = hashlib.sha256(json.dumps(to_dict(settled), sort_keys=True).encode()).hexdigest()
    if _LIVE.get("key") != key or not _LIVE["renderer"].alive():
        release_renderer()
        scene = scene_from_settled(settled, catalogue, get_lighting(lighting))
        renderer = SceneRenderer(scene, MAX_RENDER_WIDTH, MAX_RENDER_WIDTH * 3 // 4, shared=True)
        renderer.keep_passes(KEPT_PASS_BYTES)
        _LIVE.update(key=key, renderer=renderer)
    renderer = _LIVE["renderer"]
    if renderer.lighting.name != get_lighting(lighting).name:
        renderer.set_lighting(get_lighting(lighting))
    return renderer


def scene_key(job: Job) -> tuple:
    """What decides a job's scene (not its sensor, light, views or fixes): jobs with the same
    key render the same meshes, and run best one after another in one process
    (:func:`renderer_for` keeps the scene and its passes)."""
    return (job.kind, job.keys, job.seed, job.background, repr(job.table))


def release_renderer() -> None:
    """Close this process's renderer, if any (before making another elsewhere)."""
    renderer = _LIVE.pop("renderer", None)
    _LIVE.pop("key", None)
    if renderer is not None:
        renderer.close()


def run_job(job: Job, root: str | None, fixes: dict[str, ColourFix]) -> dict:
    """Render, segment and extract every view of ``job`` (see the module notes): a
    single-object job's views through their cache (:func:`cached_views`), then the fitted
    fixes' features; a multi-object job's segmentation scores."""
    if job.kind == "multi":
        return _collect(job, [_score(job, frame, seed) for frame, seed in _frames(job, root)])
    views = cached_views(job, root, fixes)
    return _collect(job, [_features(job, view, fixes, seed=job.seed + i) for i, view in enumerate(views)])


def render_views(job: Job, root: str | None, fixes: dict[str, ColourFix]) -> list[dict]:
    """Every view of a single-object ``job`` rendered and segmented, with what its fitted fixes
    and augmentation start from (:func:`_view`)."""
    return [_view(job, frame, fixes, seed) for frame, seed in _frames(job, root)]


def _frames(job: Job, root: str | None):
    """Each view of ``job`` rendered, with the view's seed (the job's seed plus its index)."""
    catalogue = _catalogue(root)
    settled = settled_scene(job, root)
    intrinsics = render_size(job.sensor)
    renderer = renderer_for(settled, catalogue, job.lighting)
    for i, camera in enumerate(cameras_for(job)):
        yield (render_frame(renderer, camera.pose, job.sensor, seed=job.seed, view_index=i,
                            rgb_intrinsics=intrinsics, name=camera.name,
                            full_masks=job.kind == "multi"),  # scored against visible masks only
               job.seed + i)


def _segment(job: Job, frame, seed: int):
    centre = invert(frame.world_from_camera) @ np.array([*BOX_CENTRE_WORLD, 1.0])
    params = SegmentationParams(box_centre=tuple(centre[:3]),
                                box_size=S1_BOX if job.kind == "turntable" else S2_BOX)
    return segment(frame.rgb, frame.depth_registered, frame.rgb_intrinsics.K, params,
                   camera_pose=frame.world_from_camera, seed=seed)


def _score(job: Job, frame, seed: int) -> dict:
    """A multi-object view's segmentation scored against its visible ground-truth masks."""
    seg = _segment(job, frame, seed)
    visible = [m for m in frame.masks_visib if m.sum() >= MIN_VISIBLE_PX]
    return {"score": score_segmentation([o.mask for o in seg.objects], visible).to_dict()}


def _view(job: Job, frame, fixes: dict[str, ColourFix], seed: int) -> dict:
    """One single-object view: whether an object was found, its shape features, its colours
    (at most :data:`MAX_COLOURS`, a seeded subsample), the features under each of
    :func:`image_fixes`, and the random state the augmentation continues from."""
    names = image_fixes(job, fixes)
    seg = _segment(job, frame, seed)
    rng = np.random.default_rng(seed)
    view = {"ok": bool(seg.objects), "shape": np.full(3, np.nan), "visual": np.full((len(names), 12), np.nan),
            "colours": np.zeros((0, 3), np.float32)}
    if seg.objects:
        obj = seg.objects[0]  # the largest cluster: the object of a single-object scene
        colours = obj.colours
        if len(colours) > MAX_COLOURS:
            colours = colours[np.sort(rng.choice(len(colours), MAX_COLOURS, replace=False))]
        view["shape"] = fit_shapes(obj.points, floor_height=0.0, seed=seed).features
        view["colours"] = np.asarray(colours, np.float32)
        stats = image_statistics(frame.rgb)  # once for every fix of this frame
        for f, name in enumerate(names):
            view["visual"][f] = _visual(fixes[name], view["colours"], stats, seed)
    view["rng"] = rng.bit_generator.state
    return view


def _visual(fix: ColourFix, colours: np.ndarray, stats, seed: int) -> np.ndarray:
    """The 12 visual features of ``colours`` under ``fix`` (with the image's ``stats``; None
    for a calibration, which reads none)."""
    fixed = fix.transform_colours(colours, stats=stats)
    visual = colour_features(fixed, space=fix.colour_space, seed=seed)
    if fix.drop_lightness:
        visual[0::3] = 0.0  # CIELAB a*b* only: L* of every colour zeroed
    return visual


def _features(job: Job, view: dict, fixes: dict[str, ColourFix], seed: int) -> dict:
    """A view's record: the cached features of the image fixes, those of the fitted fixes and
    the augmented copies computed from its colours."""
    record = {"ok": view["ok"], "shape": np.asarray(view["shape"]),
              "visual": np.full((len(job.fixes), 12), np.nan),
              "augmented": np.full((AUGMENT_COPIES if job.augment else 0, 12), np.nan)}
    if not view["ok"]:
        return record
    colours = view["colours"]
    cached_columns = {name: f for f, name in enumerate(image_fixes(job, fixes))}
    for f, name in enumerate(job.fixes):
        record["visual"][f] = (view["visual"][cached_columns[name]] if name in cached_columns
                               else _visual(fixes[name], colours, None, seed))
    if job.augment:
        rng = np.random.default_rng()
        rng.bit_generator.state = view["rng"]
        span = fixes["augmentation"].span_
        for c, copy in enumerate(augment_colours(colours, rng, AUGMENT_COPIES, span["gain_sigma"],
                                                 span["brightness_sigma"])):
            record["augmented"][c] = colour_features(copy, seed=seed)
    return record


def _collect(job: Job, records: list[dict]) -> dict:
    if job.kind == "multi":
        return {"scores": [r["score"] for r in records], "keys": list(job.keys)}
    return {"ok": np.array([r["ok"] for r in records]),
            "shape": np.stack([r["shape"] for r in records]),
            "visual": np.stack([r["visual"] for r in records]),
            "augmented": np.stack([r["augmented"] for r in records]),
            "label": np.array([job.keys[0]] * len(records))}


def with_fixes(job: Job, fixes: tuple[str, ...], augment: bool = False) -> Job:
    """The same job extracting other fixes."""
    return replace(job, fixes=fixes, augment=augment)
