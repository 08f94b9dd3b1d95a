"""Sensorised against native: the same scenes rendered through a sensor by ycbgap's renderer,
and rendered ideally then sensorised (``ycbgap sensorise --check-native``).

For each scene seed: the scene is dropped (:func:`sim.drop_scene`) and its views rendered
twice by :func:`render.render_sensor_scene` (the same cameras and lighting, drawn from the
seed), once through the sensor (the native frames) and once through :func:`ideal_profile`,
the sensor with every depth and colour stage and its ``registration_error`` off (the ideal
frames, a BOP set like any other); the ideal set is then sensorised by
:func:`benchmarks.sensorise.sensorise_dataset`. Two comparisons follow:

- realism signatures (:mod:`benchmarks.realism.signatures`): the range of each signature
  over the native frames under the scorecard's one rule
  (:func:`benchmarks.realism.judge.frame_ranges`, resampled by scene), and the sensorised
  frames' median judged against it (:func:`benchmarks.realism.judge.judge`); the ideal
  frames' median is judged too, to show which signatures the sensor moves at all;
- recognition (given a saved model set, ``ycbgap study --save-models``): every model on the
  native and the sensorised frames, paired by scene, image and ground-truth object as
  ``ycbgap evaluate --twins`` pairs them, with the accuracy of each side and the paired
  difference, each with its interval over scenes.

Where a signature's verdict is not ``ok``, :data:`WHY` says what the depth and colour alone
cannot tell the sensorised path (:mod:`render.sensorise` lists its assumptions).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from benchmarks.evaluate.labels import id_table
from benchmarks.evaluate.models import load_models, main_model
from benchmarks.evaluate.predictivity import accuracy_interval, interval_text, paired_differences
from benchmarks.evaluate.run import evaluate_models
from benchmarks.realism.frames import real_frames
from benchmarks.realism.judge import frame_ranges, judge, resampling_groups, tolerance_rule
from benchmarks.realism.report import KEYS, signatures, summarise
from benchmarks.sensorise.run import sensorise_dataset
from benchmarks.sensorise.transform import check_sensor
from render import render_sensor_scene, render_views
from render.bop import load_bop
from render.cameras import default_cameras
from render.sensor_profile import SensorProfile
from sim import Catalogue, compose_scene, drop_scene
from sim.serialize import atomic_write_bytes, dumps

#: The BOP split the three sets are written in.
SPLIT = "test"
#: The folders of the three sets under the output folder.
SETS = ("native", "ideal", "sensorised")
#: The control set's folder: the native scenes and cameras again, with other noise.
CONTROL = "native_again"
#: Added to a scene's seed for the control's noise (its cameras keep the scene's seed).
CONTROL_NOISE_OFFSET = 1_000_003

_SHADOW = ("the projector's shadow and the depth camera's view are derived from the depth "
           "registered to the colour camera: a surface the colour camera does not see casts "
           "no shadow and leaves a hole of its own in the derived depth-camera view")
_NIR = ("the near-infrared reflectance comes from the colour image, shading folded in (a "
        "shaded surface reads darker than its albedo and loses more depth to the dark-surface "
        "dropout), and the specular dropout is skipped (specularity unknown)")
_VIEW = ("the chain runs on a depth-camera view resampled from the registered ideal depth "
         "(whole millimetres), where the native chain runs on the IR camera's own render: the "
         "resampling changes the depth's structure over a few pixels")
_COLOUR = ("the colour stages start from an 8-bit sRGB image: radiance above white is "
           "clipped there and lost, and each surface's spectrum is recovered from three "
           "8-bit values, where the native path starts from the linear, unclipped render")

#: Why a signature of the sensorised frames may leave the native range: what the depth and
#: colour alone cannot tell (see :mod:`render.sensorise`).
WHY: dict[str, str] = {
    "missing": f"{_SHADOW}; {_NIR}",
    "missing_edge": _SHADOW,
    "missing_else": _NIR,
    "hole_shadow_side": _SHADOW,
    "hole_other_side": _SHADOW,
    "beyond_4m": "the ideal depth is stored in whole millimetres and registered once before "
                 "the chain registers it again",
    "C": "the disparity steps are taken on depth already rounded to whole millimetres",
    "gap_2.0_2.25_mm": "the disparity steps are taken on depth already rounded to whole millimetres",
    "gap_3.0_3.5_mm": "the disparity steps are taken on depth already rounded to whole millimetres",
    "run_px": "runs of equal depth are cut by the holes of the derived depth-camera view",
    **{key: _VIEW for key in ("sd9_2.0_mm", "sd9_2.5_mm", "sd9_3.0_mm", "acf_1", "acf_3", "acf_5")},
    "clipping": _COLOUR,
    "saturation": _COLOUR,
    "chroma": _COLOUR,
    "cast": _COLOUR,
    "r_over_g": _COLOUR,
    "b_over_g": _COLOUR,
    "noise_r": f"{_COLOUR}; the ideal image's own 8-bit quantisation adds to the sensor's noise",
    "noise_g": f"{_COLOUR}; the ideal image's own 8-bit quantisation adds to the sensor's noise",
    "noise_b": f"{_COLOUR}; the ideal image's own 8-bit quantisation adds to the sensor's noise",
}
#: Why a model's accuracy may differ between the two sides though every signature agrees.
RECOGNITION_WHY = ("the signatures are medians over frames, the classifier sees each object: "
                   "the two sides' noise is drawn independently, the sensorised side's holes "
                   "and dropouts fall where the derived passes put them (the projector's "
                   "shadow of what the colour camera sees, the dark dropout from a shaded "
                   "photo) and its colour starts from the clipped 8-bit ideal image, so a "
                   "segment and its features differ object by object; the segmentation line "
                   "shows how much of it is in the masks")
_GENERIC_WHY = "the derived passes differ from the renderer's (see render.sensorise)"


def ideal_profile(sensor: str) -> SensorProfile:
    """``sensor`` with every depth and colour stage off and no registration error: the same
    cameras, resolution and registration, the ideal image (a sensor profile).

    Parameters
    ----------
    sensor : str
        A registered sensor name.

    Returns
    -------
    SensorProfile
    """
    config = check_sensor(sensor)
    names = config.stage_names()
    off = [*names["depth_stages"], *names["colour_stages"]]
    off += [n for n in names["geometry"] if n == "registration_error"]
    return SensorProfile(config.name, {name: {"enabled": False} for name in off},
                         {"objective": "the ideal frames of the sensorised-against-native check"})


@dataclass(frozen=True)
class Scenes:
    """The scenes to render: seeds, objects and views.

    Attributes
    ----------
    seeds : tuple of int
        One scene per seed; scene ``i`` is BOP scene ``i`` of each set.
    objects : int
        Objects dropped per scene.
    views : int
        Tripod views per scene.
    names : tuple of str
        Classes to draw the objects from (empty: the whole catalogue).
    ycb_root : str or None
        Real meshes; None: the built-in stand-ins.
    """

    seeds: tuple[int, ...]
    objects: int = 5
    views: int = 2
    names: tuple[str, ...] = ()
    ycb_root: str | None = None

    def __post_init__(self) -> None:
        if not self.seeds:
            raise ValueError("--scenes must be at least 1, got no scene")
        if self.objects < 1 or self.views < 1:
            raise ValueError(f"--objects and --views must be at least 1, got {self.objects} "
                             f"and {self.views}")


def render_sets(scenes: Scenes, sensor: str, out: Path, control: bool = False) -> dict[str, Path]:
    """Render the native and the ideal set of ``scenes`` into ``out/native`` and
    ``out/ideal`` (BOP roots, split :data:`SPLIT`), and with ``control`` the native set
    again with other noise (the same cameras; ``out/native_again``); returns the roots."""
    catalogue = Catalogue.from_root(scenes.ycb_root)
    ideal = ideal_profile(sensor).sensor()
    roots = {"native": out / "native", "ideal": out / "ideal"}
    if control:
        roots[CONTROL] = out / CONTROL
    for scene_id, seed in enumerate(scenes.seeds):
        spec = compose_scene(catalogue, scenes.objects, seed, names=list(scenes.names) or None)
        settled = drop_scene(spec.with_background("room"), catalogue)
        for name, through in (("native", sensor), ("ideal", ideal)):
            render_sensor_scene(settled, catalogue, through, scenes.views, seed, roots[name],
                                split=SPLIT, scene_id=scene_id)
        if control:
            render_views(settled, catalogue, default_cameras(sensor, scenes.views, seed),
                         sensor=sensor, seed=seed + CONTROL_NOISE_OFFSET, out_dir=roots[CONTROL],
                         split=SPLIT, scene_id=scene_id)
    return roots


def signature_table(native: Sequence, sensorised: Sequence, ideal: Sequence,
                    projector_side: str = "right") -> dict[str, dict]:
    """Per signature: the native frames' median and widened range, the sensorised and ideal
    frames' medians and their verdicts against that range, and, where the sensorised
    verdict is not ``ok``, why (:data:`WHY`).

    Parameters
    ----------
    native, sensorised, ideal : sequence of benchmarks.realism.frames.MeasuredFrame
        Each set's frames (BOP scene in ``metadata["scene"]``: the native range resamples
        scenes).
    projector_side : {"right", "left"}
        The sensor's (``DepthDevice.projector_side``).

    Returns
    -------
    dict
        ``{key: {"native", "sensorised", "ideal", "range", "tol", "verdict", "ideal_verdict",
        "why"}}``; medians nan where no frame supports the signature.
    """
    rows = {name: [signatures(f, projector_side) for f in frames]
            for name, frames in (("native", native), ("sensorised", sensorised), ("ideal", ideal))}
    groups, _ = resampling_groups(native)
    ranges = frame_ranges(rows["native"], groups, KEYS)
    medians = {name: summarise(r) for name, r in rows.items()}
    table = {}
    for key in KEYS:
        band = ranges[key]
        verdict = judge(medians["sensorised"][key], band)
        table[key] = {**{name: finite_or_none(medians[name][key]) for name in SETS},
                      "range": None if band is None else [band.low, band.high],
                      "tol": None if band is None else band.tol, "verdict": verdict,
                      "ideal_verdict": judge(medians["ideal"][key], band),
                      "why": WHY.get(key, _GENERIC_WHY) if _differs(verdict, band) else None}
    return table


def _differs(verdict: str, band) -> bool:
    """Outside the native range, or nan where the native frames give a range (``n/a`` on
    both sides, a signature neither set supports, is no difference)."""
    return verdict in ("low", "high") or (verdict == "n/a" and band is not None)


def recognition_table(native: Path, sensorised: Path, models: Path, segmentation,
                      catalogue_keys: list[str], seed: int = 0) -> dict:
    """Every model of the set ``models`` on the native and the sensorised frames: each side's
    accuracy and the paired difference (native minus sensorised, per object paired by
    scene, image and ground-truth index), with intervals over scenes.

    Parameters
    ----------
    native, sensorised : path
        BOP roots (split :data:`SPLIT`).
    models : path
        A saved model set (:func:`benchmarks.evaluate.models.load_models`).
    segmentation : recognition.SegmentationParams
        The same settings on both sides.
    catalogue_keys : list of str
        The catalogue's class keys (the ``ycb`` id table reads the sensorised frames,
        which carry obj_ids, not class keys).
    seed : int
        Segmentation sampling and bootstrap seed.
    """
    entries = load_models(models)
    main = main_model(entries)
    classes = main.classes
    table = id_table("ycb", catalogue_keys)
    scored = {name: evaluate_models(load_bop(root, SPLIT), entries, segmentation, table, seed=seed)
              for name, root in (("native", native), ("sensorised", sensorised))}
    rows, segmentation_doc = [], None
    for entry in entries:
        nat, sen = scored["native"][entry.name].objects, scored["sensorised"][entry.name].objects
        diff = paired_differences(nat, sen, classes, seed)
        acc = diff["accuracy"]
        rows.append({**entry.describe(), "native": accuracy_interval(nat, classes, seed),
                     "sensorised": accuracy_interval(sen, classes, seed),
                     "paired_objects": diff["objects"], "paired_scenes": diff["clusters"],
                     "native_minus_sensorised": acc["real_minus_twin"],
                     "interval": acc["interval"],
                     "agrees": _contains_zero(acc["interval"])})
        if entry.name == main.name:
            segmentation_doc = {key: {"native": diff[key].get("real"),
                                      "sensorised": diff[key].get("twin"),
                                      "native_minus_sensorised": diff[key]["real_minus_twin"],
                                      "interval": diff[key]["interval"]}
                                for key in ("iou", "missed")}
    differing = [r["name"] for r in rows if r["agrees"] is False]
    return {"models_dir": str(models), "main_model": main.name, "classes": list(classes),
            "models": rows, "agreeing_models": sum(bool(r["agrees"]) for r in rows),
            "segmentation": segmentation_doc, "differing_models": differing,
            "why": RECOGNITION_WHY if differing else None}


def _contains_zero(interval) -> bool | None:
    lo, hi = interval
    if lo is None or hi is None:
        return None
    return lo <= 0 <= hi


def read_set(root: Path, limit: int) -> list:
    """The frames of a BOP set as the scorecard reads them (every frame up to ``limit``)."""
    return real_frames(root, limit=limit)


def check_native(sensor: str, scenes: Scenes, out: str | Path, seed: int = 0,
                 models: str | Path | None = None, segmentation=None, workers: int = 1,
                 control: bool = False) -> dict:
    """Render, sensorise and compare (see the module notes); writes ``out/consistency.json``
    and returns its document.

    Parameters
    ----------
    sensor : str
        ``kinect_v1``, ``xtion`` or ``kinect_v2``.
    scenes : Scenes
    out : path
        Holds ``native/``, ``ideal/``, ``sensorised/`` (BOP roots) and ``consistency.json``;
        refused when it holds any of the three already.
    seed : int
        The sensorise run's seed.
    models : path, optional
        A saved model set; without it no recognition comparison.
    segmentation : recognition.SegmentationParams, optional
        With ``models``: the segmentation settings.
    workers : int
        Sensorise worker processes.
    control : bool
        Also render the native set again with other noise (``out/native_again``) and
        compare it with the native set as the sensorised set is: how far two native renders
        of the same scenes differ by chance (``doc["control"]``).
    """
    config = check_sensor(sensor)
    out = Path(out)
    if models is not None and not Path(models).is_dir():
        raise ValueError(f"--models {models}: no such folder")
    earlier = [name for name in (*SETS, CONTROL) if (out / name).exists()]
    if earlier:
        raise ValueError(f"--out {out}: holds {', '.join(earlier)}/ of an earlier check (its "
                         "sensorised frames would be kept and the scenes rendered anew); give "
                         "another --out or remove them")
    roots = render_sets(scenes, sensor, out, control)
    roots["sensorised"] = out / "sensorised"
    sensorise_dataset(roots["ideal"], roots["sensorised"], sensor, seed=seed, workers=workers)
    count = len(scenes.seeds) * scenes.views
    frames = {name: read_set(roots[name], count) for name in SETS}
    doc = {"sensor": sensor, "seeds": list(scenes.seeds), "objects": scenes.objects,
           "views": scenes.views, "names": list(scenes.names), "ycb_root": scenes.ycb_root,
           "sensorise_seed": seed, "frames": {k: len(v) for k, v in frames.items()},
           "sets": {k: str(v) for k, v in roots.items()},
           "ideal_profile": ideal_profile(sensor).to_dict(), "rule": tolerance_rule(),
           "signatures": signature_table(frames["native"], frames["sensorised"],
                                         frames["ideal"], config.device.projector_side),
           "recognition": None}
    keys = Catalogue.from_root(scenes.ycb_root).keys()
    if models is not None:
        doc["recognition"] = recognition_table(roots["native"], roots["sensorised"],
                                               Path(models), segmentation, keys, seed)
    if control:
        again = read_set(roots[CONTROL], count)
        doc["control"] = {"set": str(roots[CONTROL]), "noise_offset": CONTROL_NOISE_OFFSET,
                          "signatures": signature_table(frames["native"], again, frames["ideal"],
                                                        config.device.projector_side),
                          "recognition": None if models is None else recognition_table(
                              roots["native"], roots[CONTROL], Path(models), segmentation,
                              keys, seed)}
    atomic_write_bytes(out / "consistency.json", dumps(doc).encode("utf-8"))
    return doc


#: How an interval over one scene is printed (none can be drawn).
ONE_SCENE = "[one scene]"


def _fmt(value) -> str:
    if value is None or not math.isfinite(value):
        return "n/a"
    return f"{value:.3g}" if abs(value) < 100 else f"{value:.0f}"


def _pct(value) -> str:
    return "n/a" if value is None else f"{100 * value:.1f}"


def table_lines(doc: dict) -> list[str]:
    """The printed tables of a :func:`check_native` document."""
    head = (f"{'signature':<18} {'native':>8} {'sensorised':>10} {'ideal':>8}  "
            f"{'native range':>16} {'tol':>7}  verdict (ideal's)")
    lines = [f"{doc['sensor']}: {len(doc['seeds'])} scene(s) x {doc['views']} view(s), "
             f"{doc['frames']['native']} frames per set", head, "-" * len(head)]
    whys = {}
    for key, row in doc["signatures"].items():
        span = "n/a" if row["range"] is None else f"{_fmt(row['range'][0])}-{_fmt(row['range'][1])}"
        mark = ""
        if row["why"]:
            number = whys.setdefault(row["why"], len(whys) + 1)
            mark = f"  [{number}]"
        lines.append(f"{key:<18} {_fmt(row['native']):>8} {_fmt(row['sensorised']):>10} "
                     f"{_fmt(row['ideal']):>8}  {span:>16} {_fmt(row['tol']):>7}  "
                     f"{row['verdict']} ({row['ideal_verdict']}){mark}")
    rows = doc["signatures"].values()
    ok = sum(r["verdict"] == "ok" for r in rows)
    ideal_ok = sum(r["ideal_verdict"] == "ok" for r in rows)
    neither = sum(r["range"] is None and r["sensorised"] is None for r in rows)
    lines.append(f"{ok}/{len(rows)} signatures of the sensorised frames inside the native range "
                 f"({ideal_ok} of the ideal frames')"
                 + (f", {neither} supported by neither set (n/a)" if neither else "")
                 + f"; rule: {doc['rule']}")
    lines += [f"[{n}] {text}" for text, n in whys.items()]
    rec = doc.get("recognition")
    if rec:
        lines.append(f"recognition ({rec['models_dir']}; accuracy % with 95% scene intervals; "
                     f"native minus sensorised over paired objects):")
        for row in rec["models"]:
            native = interval_text(row["native"]["interval"], single=ONE_SCENE)
            sensed = interval_text(row["sensorised"]["interval"], single=ONE_SCENE)
            diff = interval_text(row["interval"], True, single=ONE_SCENE)
            lines.append(f"  {row['name']:<28} native {_pct(row['native']['accuracy']):>5} "
                         f"{native:<14} sensorised {_pct(row['sensorised']['accuracy']):>5} "
                         f"{sensed:<14} difference {_pct(row['native_minus_sensorised']):>5} "
                         f"{diff} over {row['paired_objects']} objects")
        lines.append(f"{rec['agreeing_models']}/{len(rec['models'])} models: the paired "
                     f"difference's interval holds 0 (main model {rec['main_model']})")
        seg = rec.get("segmentation")
        if seg:
            iou, missed = seg["iou"], seg["missed"]
            lines.append(f"segmentation ({rec['main_model']}'s pairs): mean IoU native "
                         f"{_fmt(iou['native'])}, sensorised {_fmt(iou['sensorised'])}, "
                         f"difference {_fmt(iou['native_minus_sensorised'])} "
                         f"[{_fmt(iou['interval'][0])}, {_fmt(iou['interval'][1])}]; missed "
                         f"{_pct(missed['native'])}% vs {_pct(missed['sensorised'])}%")
        if rec.get("why"):
            lines.append(f"differ: {', '.join(rec['differing_models'])}: {rec['why']}")
    if doc.get("control"):
        lines += _control_lines(doc["control"])
    return lines


def _control_lines(control: dict) -> list[str]:
    rows = control["signatures"].values()
    outside = [k for k, r in control["signatures"].items() if r["why"]]
    lines = [f"control (the native scenes again, other noise): {sum(r['verdict'] == 'ok' for r in rows)}"
             f"/{len(rows)} signatures inside the native range"
             + (f"; outside: {', '.join(outside)}" if outside else "")]
    rec = control.get("recognition")
    if rec:
        diffs = [abs(r["native_minus_sensorised"]) for r in rec["models"]
                 if r["native_minus_sensorised"] is not None]
        lines.append(f"control recognition: {rec['agreeing_models']}/{len(rec['models'])} models' "
                     f"paired difference holds 0 (mean absolute difference "
                     f"{_pct(sum(diffs) / len(diffs) if diffs else None)} points)"
                     + (f"; outside: {', '.join(rec['differing_models'])}"
                        if rec["differing_models"] else ""))
    return lines


def finite_or_none(value: float) -> float | None:
    """``value``, or None where it is nan (JSON has no nan)."""
    return None if value is None or not math.isfinite(value) else float(value)
