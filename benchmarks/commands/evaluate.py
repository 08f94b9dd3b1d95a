"""``ycbgap evaluate``: trained models on a labelled real dataset, beside the accuracy the
simulated sensor predicted for the same objects.

``--real`` takes a BOP dataset root (``<root>/<split>/<scene>/``, YCB-Video's ``ycbv`` for
instance), one BOP scene folder, or a YCB ``berkeley_rgbd`` object folder. Every ground-truth
object is paired with a detection by mask IoU (>= 0.5) and scored as recognised, wrong,
``unknown`` or missed; accuracy, per-class accuracy and segmentation IoU come with intervals
that resample scenes. An object of a class outside the model, or less than 10% visible (BOP's
rule), is left out and counted with its reason; a frame without detections or without
annotated objects is a result (counted).

Segmentation (``--preset``, as ``ycbgap recognize``): ``real`` (the default) finds the table
without a camera pose; ``paper`` is Algorithm 1 as published (the authors' rig only). Both
sides run the same settings, recorded in evaluation.json.

``--model DIR`` scores one model; ``--models DIR`` every model of a saved set (``ycbgap study
--save-models``: Table I's 7 classifiers x 3 feature sets), each frame segmented and
described once and labelled by every model.

The simulated side, unless ``--no-sim``: the twins of the real frames (``ycbgap twin``: the
same objects at their ground-truth poses, the same camera) wherever the real set is a BOP
root whose every object has a pose, rendered into ``OUT/twins`` or read from ``--twins DIR``;
real and twin objects then pair by (scene, image, ground-truth index) and the paired
differences (real minus twin, per object) come with intervals over scenes. Without poses (or
with ``--no-twins``), scenes of the same objects rendered through ``--sensor`` (``xtion`` for
YCB-Video), said on stdout and in evaluation.json; or the dataset ``--sim`` names. A ``--sim``
dataset of other classes than the real frames' is refused unless ``--allow-other-classes``
(then recorded). Per model: real and simulated accuracy and the prediction error (simulated
minus real) with its interval; over the models: Pearson r, Spearman rho and MMRV between
simulated and real accuracy with scene-bootstrap intervals (:mod:`benchmarks.evaluate.
predictivity`). Writes ``OUT/evaluation.json``, ``OUT/confusion.png`` and, with a simulated
side, ``OUT/predictivity.png`` (simulated against real accuracy, one point per model); all
are computed before the first is written.
"""

from __future__ import annotations

import io
import json
import logging
from pathlib import Path

import numpy as np

from benchmarks.evaluate import id_table, prediction_error, simulated_counterpart, summarise
from benchmarks.evaluate.labels import ID_MAPS, frame_classes
from benchmarks.evaluate.models import load_models, main_model, single_model
from benchmarks.evaluate.predictivity import accuracy_interval, interval_text, paired_differences, predictivity
from benchmarks.evaluate.run import evaluate_models
from benchmarks.evaluate.score import records_to_json
from benchmarks.evaluate.twins import build_twins, has_pose
from render.loaders import load_berkeley_rgbd, load_bop, load_bop_scene
from sim.catalogue import Catalogue
from sim.serialize import atomic_write_bytes

from .common import (
    add_sensor_profile,
    add_ycb_root,
    env_ycb_root,
    non_negative_int,
    out_dir,
    positive_int,
    sensor_profile,
)
from .recognize import PRESETS, segmentation_params

log = logging.getLogger(__name__)


def register(subparsers) -> None:
    """Add the ``evaluate`` subcommand."""
    p = subparsers.add_parser("evaluate", help="score a model on labelled real frames against "
                                               "the accuracy the simulator predicted",
                              description=__doc__)
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--model", type=Path, help="model directory (ycbgap study's model/)")
    which.add_argument("--models", type=Path, metavar="DIR",
                       help="a saved model set (ycbgap study --save-models: OUT/models, or the "
                            "study's OUT): score every model in it")
    p.add_argument("--real", type=Path, required=True, metavar="DATASET",
                   help="BOP root, BOP scene folder or berkeley_rgbd object folder")
    p.add_argument("--split", default="test", help="BOP split (default: test)")
    p.add_argument("--id-map", default=None,
                   help=f"what BOP obj_ids mean: {' or '.join(ID_MAPS)} or a JSON file "
                        "{\"id\": \"class\"} (default: ycbv when the dataset folder is named "
                        "ycbv, else ycb; frames written by ycbgap carry their classes)")
    p.add_argument("--max-frames", type=positive_int, default=None, help="score at most N real frames")
    p.add_argument("--sensor", default=None,
                   help="simulated sensor (default: xtion for ycbv, else kinect_v1)")
    add_sensor_profile(p)
    p.add_argument("--sim", type=Path, default=None, metavar="DIR",
                   help="a simulated BOP dataset to score instead of rendering one (of the "
                        "real frames' classes)")
    p.add_argument("--allow-other-classes", action="store_true",
                   help="compare with a --sim dataset of other classes than the real frames' "
                        "(recorded in evaluation.json)")
    p.add_argument("--sim-scenes", type=positive_int, default=4, help="scenes to render (default 4)")
    p.add_argument("--sim-views", type=positive_int, default=2, help="views per scene (default 2)")
    p.add_argument("--twins", type=Path, default=None, metavar="DIR",
                   help="a twin set of the real frames (ycbgap twin) as the simulated side "
                        "(default: rendered into OUT/twins when every real object has a pose)")
    p.add_argument("--no-twins", action="store_true",
                   help="the simulated counterpart even where the real frames have poses")
    p.add_argument("--no-sim", action="store_true", help="score the real frames only")
    p.add_argument("--preset", choices=PRESETS, default="real",
                   help="segmentation settings, as ycbgap recognize: real (default: table found "
                        "without a pose), paper (Algorithm 1 as published), authors")
    p.add_argument("--params", type=Path, default=None,
                   help="JSON of SegmentationParams fields to override (as ycbgap recognize)")
    p.add_argument("--fast", action="store_true",
                   help="the 30 Hz segmentation settings of the preset")
    p.add_argument("--seed", type=non_negative_int, default=0)
    p.add_argument("--workers", type=positive_int, default=1,
                   help="render processes for the twins or --sim-scenes")
    add_ycb_root(p)
    p.add_argument("--out", type=out_dir, required=True, metavar="DIR")
    p.set_defaults(func=run)


def _dataset(option: str, path: Path, split: str):
    """A function yielding the frames of dataset ``path`` lazily (checked now, read later);
    errors name ``option``."""
    if not path.is_dir():
        raise ValueError(f"{option} {path}: {'not a' if path.exists() else 'no such'} folder")
    if (path / "scene_camera.json").is_file():
        return lambda: load_bop_scene(path)
    if (path / split).is_dir():
        return lambda: load_bop(path, split)
    if (path / "calibration.h5").is_file():
        return lambda: load_berkeley_rgbd(path)
    raise ValueError(f"{option} {path}: neither a BOP root with a {split!r} split, a BOP scene "
                     "(scene_camera.json) nor a berkeley_rgbd folder (calibration.h5)")


def _other_classes(sim: set, real: set, path) -> ValueError:
    diff = "; ".join(f"{side} only: {sorted(c)}" for side, c in
                     (("simulated", sim - real), ("real", real - sim)) if c)
    return ValueError(f"--sim {path}: holds other classes than the real frames ({diff}): the "
                      "prediction error would compare different objects; pass "
                      "--allow-other-classes to compare them anyway")


def _of_real_classes(frames, table, model_classes: set, real: set, path):
    """``frames``, refusing the first that holds a scored class the real frames lack (before
    any recognition runs on it)."""
    for frame in frames:
        classes = set(frame_classes(frame.obj_ids, frame.object_keys, table)) & model_classes
        if classes - real:
            raise _other_classes(classes, real, path)
        yield frame


def _default_id_map(path: Path) -> str:
    return "ycbv" if any(p.name.lower() == "ycbv" for p in (path, *path.parents)) else "ycb"


def _default_sensor(path: Path, id_map: str) -> str:
    """``xtion`` (YCB-Video's camera) for the ``ycbv`` table or a folder named ycbv...,
    else ``kinect_v1``."""
    ycbv = id_map == "ycbv" or any(p.name.lower().startswith("ycbv") for p in (path, *path.parents))
    return "xtion" if ycbv else "kinect_v1"


def _pyplot():
    """matplotlib.pyplot on the Agg backend."""
    import matplotlib  # lazy: start-up cost of ycbgap --help (matplotlib)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy: start-up cost of ycbgap --help (matplotlib)

    return plt


def _confusion_png(confusion: dict, title: str) -> bytes:
    plt = _pyplot()
    rows, cols = confusion["rows"], confusion["columns"]
    counts = np.asarray(confusion["counts"], float).reshape(len(rows), len(cols))
    fig, ax = plt.subplots(figsize=(1.0 + 0.45 * len(cols), 1.0 + 0.4 * max(1, len(rows))))
    share = counts / np.maximum(counts.sum(1, keepdims=True), 1)
    ax.imshow(share if counts.size else np.zeros((1, 1)), cmap="Blues", vmin=0, vmax=1)
    for (i, j), n in np.ndenumerate(counts):
        if n:
            ax.text(j, i, int(n), ha="center", va="center", fontsize=7,
                    color="white" if share[i, j] > 0.5 else "black")
    ax.set_xticks(range(len(cols)), cols, rotation=90, fontsize=7)
    ax.set_yticks(range(len(rows)), rows, fontsize=7)
    ax.set_xlabel("recognised as")
    ax.set_ylabel("true class")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    return buffer.getvalue()


def _line(name: str, summary: dict) -> str:
    o = summary["overall"]
    iou = "n/a" if summary["mean_iou"] is None else f"{summary['mean_iou']:.3f}"
    if not o["objects"]:
        return f"{name}: no object scored; mean IoU {iou}"
    lo, hi = o["interval"]
    ci = "[one scene: no interval]" if lo is None else f"[{100 * lo:.1f}, {100 * hi:.1f}]"
    return (f"{name}: accuracy {100 * o['accuracy']:.1f}% {ci} over "
            f"{o['objects']} objects in {o['clusters']} scenes; mean IoU {iou}; "
            f"missed {summary['missed']}, unknown {summary['unknown']}")


def _notes(summary: dict) -> list[str]:
    """The frame counts and the left-out objects, each with its reason."""
    f = summary["frames"]
    lines = [f"  frames: {f['scored']} scored, {f['without_detections']} without detections, "
             f"{f['without_objects']} without annotated objects"]
    gone = {k: v for k, v in summary["left_out"].items() if v["count"]}
    if gone:
        parts = [f"{v['count']} {v['reason']}" + (f" ({', '.join(v['classes'])})"
                                                  if v.get("classes") else "")
                 for v in gone.values()]
        lines.append(f"  {sum(v['count'] for v in gone.values())} objects left out: "
                     + "; ".join(parts))
    return lines


def _error_line(e: dict) -> str:
    lo, hi = e["interval"]
    ci = "no interval: one scene" if lo is None else f"[{100 * lo:+.1f}, {100 * hi:+.1f}]"
    return (f"sim-to-real prediction error (simulated minus real): "
            f"{100 * e['sim_minus_real']:+.1f} points {ci}")


class _PoseWatch:
    """The frames of an iterator, passed on unchanged, noting the first frame whose objects
    lack a pose (twins need one for every object)."""

    def __init__(self, frames):
        self.frames, self.first_without = frames, None

    def __iter__(self):
        for n, frame in enumerate(self.frames):
            if self.first_without is None and not has_pose(frame):
                self.first_without = (f"{frame.metadata.get('scene', '?')}/"
                                      f"{frame.metadata.get('view', n)}")
            yield frame


def _twin_plan(args, watch: _PoseWatch, real_classes: list[str], catalogue) -> tuple[str, str]:
    """("twins", why) or ("counterpart", why not twins) for a run without --sim;
    ``real_classes``: the class of every real ground-truth object."""
    if args.twins is not None:
        return "twins", f"the twin set {args.twins} (--twins)"
    if args.no_twins:
        return "counterpart", "--no-twins"
    if not ((args.real / args.split).is_dir() or (args.real / "scene_camera.json").is_file()):
        return "counterpart", (f"--real {args.real} is neither a BOP root with a {args.split!r} "
                               "split nor a BOP scene: twins are rendered from BOP frames")
    if watch.first_without is not None:
        return "counterpart", (f"the real set has no poses (frame {watch.first_without}: "
                               "scene_gt.json without cam_R_m2c/cam_t_m2c): twins need them")
    unknown = sorted({c for c in real_classes if c not in catalogue})
    if unknown:
        return "counterpart", f"no mesh of {unknown} in the catalogue: twins need one per object"
    return "twins", f"rendered into {args.out / 'twins'} (the real set has poses)"


def _sim_frames(args, doc, side: str, sensor: str, requested, table, classes, root, id_map):
    """(frames, the dataset's path) of the simulated side ``side``."""
    real_classes = doc["real"]["classes"]
    if side == "dataset":
        frames = _dataset("--sim", args.sim, "test")()
        if not args.allow_other_classes:
            frames = _of_real_classes(frames, table, set(classes), set(real_classes), args.sim)
        return frames, args.sim
    profile = sensor_profile(args)
    as_data = None if profile is None else profile.to_dict()
    if side == "twins":
        path = args.twins if args.twins is not None else build_twins(
            args.real, args.out / "twins", split=args.split, sensor=sensor, seed=args.seed,
            ycb_root=None if root is None else str(root), id_map=id_map, limit=args.max_frames,
            workers=args.workers, sensor_profile=as_data)
        return _dataset("--twins", Path(path), args.split)(), Path(path)
    path = simulated_counterpart(requested, sensor, args.out / "sim", args.sim_scenes,
                                 args.sim_views, args.seed, None if root is None else str(root),
                                 workers=args.workers,
                                 sensor_profile=as_data)
    return _dataset("--sim", Path(path), "test")(), Path(path)


def _model_rows(entries, real, sim, paired: bool, classes, seed: int) -> list[dict]:
    """Per model: real and simulated accuracy, the prediction error (simulated minus real)
    and, with twins, the paired differences (real minus twin)."""
    rows = []
    for entry in entries:
        row = {**entry.describe(), "real": accuracy_interval(real[entry.name].objects, classes, seed)}
        if sim is not None:
            row["sim"] = accuracy_interval(sim[entry.name].objects, classes, seed)
            if row["real"]["objects"] and row["sim"]["objects"]:
                if paired:
                    diff = paired_differences(real[entry.name].objects, sim[entry.name].objects,
                                              classes, seed)
                    acc = diff["accuracy"]
                    row["paired"] = {k: v for k, v in diff.items() if k != "pairs"}
                    row["prediction_error"] = None if acc["real_minus_twin"] is None else {
                        "sim_minus_real": -acc["real_minus_twin"],
                        "interval": [None if v is None else -v for v in acc["interval"][::-1]],
                        "paired": True, "objects": diff["objects"]}
                else:
                    row["prediction_error"] = {**prediction_error(
                        real[entry.name].objects, sim[entry.name].objects, classes, seed),
                        "paired": False}
        rows.append(row)
    return rows


def _segmentation(real, sim, classes, seed: int) -> dict:
    """Segmentation real against twin (the model's labels play no part): mean IoU, missed
    objects and merges on each side, and the paired IoU and missed differences."""
    out = {}
    for side, scored_ in (("real", real), ("twin", sim)):
        s = summarise(scored_.objects, classes, seed, frames=scored_.frames)
        out[side] = {"mean_iou": s["mean_iou"], "iou_interval": s["iou_interval"],
                     "missed": s["missed"], "objects": s["overall"]["objects"],
                     "merged_objects": s["frames"]["merged_objects"]}
    diff = paired_differences(real.objects, sim.objects, classes, seed)
    out["paired"] = {"objects": diff["objects"], "iou": diff["iou"], "missed": diff["missed"]}
    return out


def _table_lines(rows: list[dict]) -> list[str]:
    lines = []
    for row in rows:
        r = row["real"]
        text = (f"  {row['name']}: real "
                + ("n/a" if r["accuracy"] is None else f"{100 * r['accuracy']:.1f}% {interval_text(r['interval'])}"))
        if "sim" in row:
            s = row["sim"]
            text += (", sim " + ("n/a" if s["accuracy"] is None
                                 else f"{100 * s['accuracy']:.1f}% {interval_text(s['interval'])}"))
        if row.get("prediction_error"):
            e = row["prediction_error"]
            text += f", error {100 * e['sim_minus_real']:+.1f} {interval_text(e['interval'], True)}"
        lines.append(text)
    return lines


def _predictivity_line(p: dict) -> str:
    def one(key, fmt="{:+.2f}"):
        value, (lo, hi) = p[key], p[f"{key}_interval"]
        text = "undefined" if value is None else fmt.format(value)
        return text + ("" if lo is None else f" [{fmt.format(lo)}, {fmt.format(hi)}]")

    return (f"predictivity over {p['models']} models: Pearson r {one('pearson_r')}, "
            f"Spearman rho {one('spearman_rho')}, MMRV {one('mmrv', '{:.3f}')} "
            f"(bootstrap over {p['bootstrap']['real_scenes']} real scenes)")


def _predictivity_png(rows: list[dict], title: str) -> bytes:
    """Simulated against real accuracy, one point per model (colour: classifier, marker:
    feature set), the diagonal drawn."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 5.0))
    ax.plot([0, 100], [0, 100], color="0.6", lw=1, ls="--", label="simulated = real")
    markers = {"shape": "s", "visual": "^", "shape+visual": "o"}
    names = list(dict.fromkeys(row["classifier"] for row in rows))
    colours = {n: plt.get_cmap("tab10")(i % 10) for i, n in enumerate(names)}
    for row in rows:
        if row.get("sim", {}).get("accuracy") is None or row["real"]["accuracy"] is None:
            continue
        ax.scatter([100 * row["sim"]["accuracy"]], [100 * row["real"]["accuracy"]], s=36,
                   marker=markers.get(row["features"], "o"), color=colours[row["classifier"]],
                   edgecolors="black", linewidths=0.4)
    for n in names:
        ax.scatter([], [], marker="o", color=colours[n], label=n)
    for features, marker in markers.items():
        if any(row["features"] == features for row in rows):
            ax.scatter([], [], marker=marker, color="white", edgecolors="black", label=features)
    ax.set_xlim(0, 100)
    ax.set_ylim(0, 100)
    ax.set_aspect("equal")
    ax.set_xlabel("simulated accuracy (%)")
    ax.set_ylabel("real accuracy (%)")
    ax.set_title(title, fontsize=9)
    ax.legend(loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=7, frameon=False)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    return buffer.getvalue()


#: Options that choose the simulated side in contradicting ways.
_CONFLICTS = (("--twins", "--sim"), ("--twins", "--no-sim"), ("--twins", "--no-twins"))


def _check_options(args) -> None:
    """Contradicting simulated-side options, refused before any work."""
    given = {"--twins": args.twins is not None, "--sim": args.sim is not None,
             "--no-twins": args.no_twins, "--no-sim": args.no_sim}
    for a, b in _CONFLICTS:
        if given[a] and given[b]:
            raise ValueError(f"{a} and {b} cannot be combined: each chooses the simulated side")
    if args.sensor_profile is not None and not args.no_sim and (args.sim is not None
                                                                or args.twins is not None):
        given = "--sim" if args.sim is not None else "--twins"
        raise ValueError(f"--sensor-profile {args.sensor_profile}: renders the simulated side, "
                         f"but {given} gives frames already rendered; leave one of them out")
    sensor_profile(args)  # the profile checked (and its base against --sensor) before any work


def _simulated_side(args, doc, watch, entries, params, table, catalogue, root, id_map,
                    classes) -> tuple[dict | None, bool]:
    """Score the simulated side with every model; (model name -> Scored, paired) or
    (None, False) when there is nothing to compare."""
    real_classes = doc["real"]["classes"]
    if not real_classes:
        doc["sim"] = None
        doc["sim_skipped"] = "no real object was scored: nothing to compare"
        print(f"simulated side skipped: {doc['sim_skipped']}")
        return None, False
    profile = sensor_profile(args)
    sensor = args.sensor or (profile.base if profile is not None else _default_sensor(args.real, id_map))
    requested = None
    if args.sim is not None:
        side, why = "dataset", f"the dataset {args.sim} (--sim)"
    else:
        side, why = _twin_plan(args, watch, [r["true"] for r in doc["real_objects"]], catalogue)
    if side == "counterpart":
        requested = [c for c in real_classes if c in catalogue]
        if not requested:
            raise ValueError("no class of the real frames is both in the model and in the "
                             "catalogue: nothing to simulate (use --no-sim)")
        why = f"the simulated counterpart ({args.sim_scenes} scenes x {args.sim_views} views): {why}"
    print(f"simulated side: {side}, {why}")
    doc["sim_side"] = {"kind": side, "reason": why, "sensor": sensor,
                       **({} if profile is None else {"sensor_profile": str(args.sensor_profile)})}
    frames, path = _sim_frames(args, doc, side, sensor, requested, table, classes, root, id_map)
    sim = evaluate_models(frames, entries, params, table, seed=args.seed)
    main = main_model(entries).name
    summary = summarise(sim[main].objects, classes, args.seed, frames=sim[main].frames)
    if side == "dataset" and not args.allow_other_classes and summary["classes"] != real_classes:
        raise _other_classes(set(summary["classes"]), set(real_classes), args.sim)
    doc["sim"] = {**summary, "sensor": sensor, "dataset": str(path)}
    if requested is not None:
        doc["sim"]["requested_classes"] = requested
    doc["sim_objects"] = records_to_json(sim[main].objects)
    print(_line(f"simulated ({side}, {sensor})", doc["sim"]))
    print("\n".join(_notes(doc["sim"])))
    if summary["classes"] != real_classes:
        print(f"  note: other classes than the real frames' (simulated {summary['classes']}, "
              f"real {real_classes})")
    return sim, side == "twins"


def run(args) -> int:
    """Score the models on the real frames and the simulated side; returns 0."""
    _check_options(args)
    real_frames = _dataset("--real", args.real, args.split)
    if args.sim is not None and not args.no_sim:
        _dataset("--sim", args.sim, "test")
    if args.twins is not None:
        _dataset("--twins", args.twins, args.split)
    entries = load_models(args.models) if args.models is not None else [single_model(args.model)]
    main = main_model(entries)
    classes = main.classes
    root = args.ycb_root or env_ycb_root()
    catalogue = Catalogue.from_root(root)
    id_map = args.id_map or _default_id_map(args.real)
    table = id_table(id_map, catalogue.keys())
    params = segmentation_params(args.preset, args.fast, args.params)
    watch = _PoseWatch(real_frames())
    real = evaluate_models(watch, entries, params, table, seed=args.seed, limit=args.max_frames)
    if not real[main.name].frames:
        raise ValueError(f"--real {args.real}: no labelled frame found")
    doc = {"real": summarise(real[main.name].objects, classes, args.seed,
                             frames=real[main.name].frames),
           "real_objects": records_to_json(real[main.name].objects),
           "model": str(args.model if args.model is not None else main.path),
           "main_model": main.name, "models_dir": None if args.models is None else str(args.models),
           "dataset": str(args.real), "id_map": str(id_map), "seed": args.seed,
           "preset": args.preset, "fast": bool(args.fast),
           "params_file": None if args.params is None else str(args.params),
           "segmentation_params": params.to_dict(),
           "real_poses": watch.first_without is None,
           "sim_side": None}
    print(_line("real" if len(entries) == 1 else f"real ({main.name})", doc["real"]))
    print("\n".join(_notes(doc["real"])))
    sim, paired = None, False
    if not args.no_sim:
        doc["allow_other_classes"] = bool(args.allow_other_classes)
        sim, paired = _simulated_side(args, doc, watch, entries, params, table, catalogue, root,
                                      id_map, classes)
    rows = _model_rows(entries, real, sim, paired, classes, args.seed)
    doc["models"] = rows
    doc["prediction_error"] = rows[[e.name for e in entries].index(main.name)].get("prediction_error")
    if sim is not None:
        if doc["prediction_error"] is None:
            print("no prediction error: no simulated object was scored")
        else:
            print(_error_line(doc["prediction_error"]))
    if len(entries) > 1:
        print("per model (accuracy with 95% scene intervals):")
        print("\n".join(_table_lines(rows)))
    doc["predictivity"] = None
    if sim is not None and len(entries) > 1 and all(r.get("sim", {}).get("objects") for r in rows):
        doc["predictivity"] = predictivity([real[e.name].objects for e in entries],
                                           [sim[e.name].objects for e in entries], classes,
                                           paired=paired, seed=args.seed)
        print(_predictivity_line(doc["predictivity"]))
    doc["segmentation_vs_twin"] = (_segmentation(real[main.name], sim[main.name], classes, args.seed)
                                   if paired else None)
    if paired:
        seg = doc["segmentation_vs_twin"]
        iou = {k: "n/a" if seg[k]["mean_iou"] is None else f"{seg[k]['mean_iou']:.3f}"
               for k in ("real", "twin")}
        print(f"segmentation, real against twin: mean IoU {iou['real']} vs {iou['twin']}; "
              f"missed {seg['real']['missed']} vs {seg['twin']['missed']}; "
              f"merged objects {seg['real']['merged_objects']} vs {seg['twin']['merged_objects']}")
    files = {"evaluation.json": json.dumps(doc, indent=1, sort_keys=True, allow_nan=False).encode(),
             "confusion.png": _confusion_png(doc["real"]["confusion"], f"real: {args.real.name}")}
    if sim is not None:
        files["predictivity.png"] = _predictivity_png(rows, f"{args.real.name}: simulated "
                                                            f"({doc['sim_side']['kind']}) against real")
    args.out.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        atomic_write_bytes(args.out / name, data)
    print(f"wrote {', '.join(str(args.out / n) for n in files)}")
    return 0
