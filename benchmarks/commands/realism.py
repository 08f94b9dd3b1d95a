"""``ycbgap realism``: real frames against simulated frames, signature by signature, judged by
the real frames' own range (or the built-in Kinect v1 references); ``--fit`` fits a sensor's
marked assumptions to the real frames and writes a sensor profile (benchmarks/realism)."""

from __future__ import annotations

import dataclasses
import logging
import sys
import time
from pathlib import Path

from benchmarks.evaluate.labels import ID_MAPS
from benchmarks.realism.fit import FIT_SPACE, coordinate_fit, fit_space, verdict_counts
from benchmarks.realism.frames import (
    MeasuredFrame,
    SimulationPlan,
    chain_frames,
    ideal_views,
    parse_intrinsics,
    real_frames,
    simulated_frames,
    simulation_intrinsics,
)
from benchmarks.realism.judge import builtin_ranges, frame_ranges, resampling_groups, tolerance_rule
from benchmarks.realism.report import (
    KEYS,
    figure_png,
    json_ready,
    report_json,
    signatures,
    summarise,
    table_lines,
    write_outputs,
)
from benchmarks.realism.signatures import REFERENCE_FRAMES
from benchmarks.realism.twins import SIM_SIDES, SimSide, choose_side, twin_frames, twin_ideals, twin_measured
from render.sensor_profile import SensorProfile, write_profile
from render.sensors import SENSORS
from sim.serialize import atomic_write_bytes, dumps

from .common import (
    add_sensor_profile,
    add_ycb_root,
    env_ycb_root,
    non_negative_int,
    positive_int,
    sensor_profile,
)

log = logging.getLogger(__name__)

AGAINST = ("frames", "builtin")


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "realism", help="compare real RGB-D frames with simulated ones, signature by signature",
        description="Measure depth signatures (quantisation levels, 9x9 plane residual, noise "
                    "autocorrelation and runs, missing data at edges and elsewhere, holes on the "
                    "projector-shadow side, range past 4 m) and colour signatures (cast, chroma, "
                    "saturation, flat-region noise, clipping) of real frames and of simulated "
                    "frames: the twins of the real frames when they are a BOP set with poses "
                    "(their objects at their ground-truth poses, their camera, through --sensor, "
                    "written to OUT/twins), else frames of matching geometry (a room view and "
                    "table scenes rendered with the real frames' intrinsics), or the BOP frames "
                    "of --sim; judge "
                    "them against the range of the given real frames widened by one tolerance rule "
                    "(docs/realism.md), or with --against builtin the built-in Kinect v1 "
                    "references; write OUT/realism.json and OUT/realism.png. With --fit, fit the "
                    "sensor's marked assumptions to the real frames (some held out) and write the "
                    "profile to --out FILE.json. Definitions: benchmarks/realism/signatures.py.")
    parser.add_argument("--real", type=Path, required=True, metavar="DIR",
                        help="real frames: a folder with rgb.png and depth.png, a TUM or Open3D "
                             "RGB-D folder, a BOP scene, split or dataset root (its first split by name), or a "
                             "YCB berkeley_rgbd object")
    parser.add_argument("--intrinsics", default=None, metavar="fx,fy,cx,cy",
                        help="the real depth image's intrinsics where the folder has none "
                             "(default for TUM folders: the fr1/fr2/fr3 values by folder name)")
    parser.add_argument("--depth-scale", type=float, default=None, metavar="UNITS",
                        help="depth units per metre of bare, TUM and Open3D folders (TUM: 5000); "
                             "depth whose median is not 0.2-20 m away is refused")
    parser.add_argument("--max-real", type=positive_int, default=3, metavar="N",
                        help="real frames to measure (default 3): the folder is listed, and only the "
                             "frames at positions round(i (n-1) / (N-1)) of its n are read, the "
                             "first and the last among them")
    parser.add_argument("--sensor", choices=sorted(SENSORS), default=None,
                        help="sensor model of the simulated frames (default kinect_v1, or the "
                             "--sensor-profile's base)")
    add_sensor_profile(parser)
    parser.add_argument("--against", choices=AGAINST, default="frames",
                        help="what the verdict compares with: frames (default), the range of the "
                             "--real frames themselves; builtin, the Kinect v1 references written "
                             "in code (docs/references.md)")
    parser.add_argument("--sim", type=Path, default=None, metavar="DIR",
                        help="score these simulated frames (a BOP scene, split or root, e.g. "
                             "twins of the real frames) instead of rendering the command's own "
                             "scenes")
    parser.add_argument("--sim-side", choices=SIM_SIDES, default=None,
                        help="the simulated side: twins, the twins of the real frames read (their "
                             "objects at their ground-truth poses, their camera and plane; needs a "
                             "BOP set with poses), or scenes, the command's own scene geometry "
                             "(--scenes, --views, --table-views); default twins when the real "
                             "frames carry poses, else scenes; --sim wins over both")
    parser.add_argument("--id-map", default="ycb",
                        help=f"with twins: what the real BOP obj_ids mean, {' or '.join(ID_MAPS)} "
                             "or a JSON file {\"id\": \"class\"} (default: ycb)")
    parser.add_argument("--max-sim", type=positive_int, default=8, metavar="N",
                        help="frames of --sim to measure, spread as --max-real (default 8)")
    parser.add_argument("--fit", action="store_true",
                        help="fit the sensor's marked assumptions (exposure, white balance, tone "
                             "curve, sensor noise, depth noise, depth quantisation; bounds in "
                             "benchmarks/realism/fit.py) to the real frames, holding some out, and "
                             "write the sensor profile to --out (a .json file)")
    parser.add_argument("--holdout", default=None, metavar="SCENE",
                        help="with --fit: the BOP scene of the real frames held out of the fit and "
                             "judged after it (default: the last scene when the frames come from "
                             "two or more, else every second frame)")
    parser.add_argument("--scenes", type=positive_int, default=2, metavar="S",
                        help="simulated table scenes (default 2; the first also gives the room view)")
    parser.add_argument("--views", type=positive_int, default=2, metavar="V",
                        help="views per table scene (default 2)")
    parser.add_argument("--objects", type=positive_int, default=4, metavar="K",
                        help="objects per table scene (default 4)")
    parser.add_argument("--background", choices=("room", "void"), default="room",
                        help="what surrounds the simulated tables (default room: floor and walls)")
    parser.add_argument("--table-views", choices=("desk", "tripod"), default="desk",
                        help="where the table views stand: desk (default), the real office frames' "
                             "geometry, the table whole with floor and walls, 1.2-1.8 m away; tripod, "
                             "the study's Kinect tripod at 0.8-1.2 m")
    parser.add_argument("--seed", type=non_negative_int, default=0, help="seed of the simulated scenes")
    parser.add_argument("--projector-side", choices=("right", "left"), default="right",
                        help="side of the IR camera the projector sits on (Kinect v1: right)")
    parser.add_argument("--no-real-images", action="store_true",
                        help="leave the real frames' pixels out of the figure (a second simulated "
                             "frame takes their panels; the curves still show the real "
                             "measurements)")
    add_ycb_root(parser)
    parser.add_argument("--out", type=Path, required=True, metavar="DIR",
                        help="output folder (with --fit: the profile file, FILE.json, the fit's "
                             "report beside it as FILE.fit.json)")
    parser.set_defaults(func=run)


def _plan(args) -> SimulationPlan:
    """The simulation ``args`` ask for; a ``--sensor-profile`` travels in it as data."""
    ycb_root = args.ycb_root or env_ycb_root()
    profile = sensor_profile(args)
    name = profile.base if profile else (args.sensor or "kinect_v1")
    return SimulationPlan(name, args.scenes, args.views, args.objects, args.seed,
                          str(ycb_root) if ycb_root else None, args.background, args.table_views,
                          profile.to_dict() if profile else None)


def _sim_frames(path: Path, limit: int) -> list[MeasuredFrame]:
    """Simulated frames read from disk (``--sim``), read as the real ones are."""
    try:
        frames = real_frames(path, None, None, limit)
    except ValueError as exc:
        raise ValueError(str(exc).replace("--real", "--sim", 1)) from None
    return [dataclasses.replace(f, kind="table") for f in frames]


def _ranges(args, real, real_sigs) -> tuple[dict, dict]:
    """The ranges the verdict uses and what they rest on."""
    if args.against == "builtin":
        return builtin_ranges(KEYS), {
            "kind": "builtin", "frames": list(REFERENCE_FRAMES), "source": "docs/references.md",
            "resampled_over": f"{len(REFERENCE_FRAMES)} frames", "rule": tolerance_rule()}
    groups, what = resampling_groups(real)
    return frame_ranges(real_sigs, groups, KEYS), {
        "kind": "frames", "real": str(args.real), "frames": [f.name for f in real],
        "resampled_over": what, "rule": tolerance_rule()}


def _twins(args, plan: SimulationPlan, side: SimSide, real: list[MeasuredFrame]) -> list[MeasuredFrame]:
    """The twins of ``real`` under ``--out``/twins (:func:`benchmarks.realism.twins.twin_frames`);
    when twins were the default, a failure says how to ask for the scenes instead."""
    try:
        frames, _ = twin_frames(real, side, args.out, **_twin_settings(args, plan))
    except ValueError as exc:
        if args.sim_side is None:
            raise ValueError(f"{exc} (the simulated side defaults to twins for a BOP set with "
                             "poses; --sim-side scenes renders the command's own scenes)") from None
        raise
    return frames


def _twin_settings(args, plan: SimulationPlan) -> dict:
    return {"sensor": plan.sensor, "sensor_profile": plan.profile, "seed": args.seed,
            "ycb_root": plan.ycb_root, "id_map": args.id_map}


def _simulated(args, plan: SimulationPlan, side: SimSide, real: list[MeasuredFrame]):
    """The simulated frames of ``side`` and what they are, in words."""
    sensor = plan.sensor_config()
    if side.side == "sim":
        sim = _sim_frames(args.sim, args.max_sim)
        return sim, f"{len(sim)} frame(s) of {args.sim}"
    if side.side == "twins":
        sim = _twins(args, plan, side, real)
        return sim, (f"the {len(sim)} twin(s) of the real frames through {sensor.name} "
                     f"(in {args.out / 'twins'}, seed {args.seed})")
    k = simulation_intrinsics(real[0]) or sensor.rgb_intrinsics
    sim = simulated_frames(plan, k, real[0].form == "registered")
    room = "room view + " if args.background == "room" else ""
    return sim, (f"{len(sim)} frame(s) through {sensor.name} ({room}{args.scenes} table scene(s) "
                 f"x {args.views} {args.table_views} view(s), background {args.background}, "
                 f"seed {args.seed})")


def run(args) -> int:
    start = time.perf_counter()
    if args.fit:
        return run_fit(args, start)
    plan = _plan(args)  # a bad --sensor-profile stops before any frame is read
    sensor = plan.sensor_config()
    side = choose_side(args.sim_side, args.real, args.sim)
    intrinsics = parse_intrinsics(args.intrinsics) if args.intrinsics else None
    real = real_frames(args.real, intrinsics, args.depth_scale, args.max_real)
    real_sigs = [signatures(f, args.projector_side) for f in real]
    sim, described = _simulated(args, plan, side, real)
    sim_sigs = [signatures(f, args.projector_side) for f in sim]
    ranges, against = _ranges(args, real, real_sigs)
    settings = {"real": str(args.real), "sensor": sensor.name,
                "sensor_profile": str(args.sensor_profile) if args.sensor_profile else None,
                "sim": str(args.sim) if args.sim else None, "against": args.against,
                "sim_side": side.side, "sim_side_why": side.why,
                "twins": str(args.out / "twins") if side.side == "twins" else None,
                "id_map": args.id_map,
                "scenes": args.scenes, "views": args.views, "objects": args.objects, "seed": args.seed,
                "projector_side": args.projector_side, "ycb_root": plan.ycb_root,
                "depth_form": real[0].form, "background": args.background,
                "table_views": args.table_views}
    report = report_json(real, real_sigs, sim, sim_sigs, settings, ranges, against)
    print(f"real: {len(real)} frame(s) of {args.real} ({real[0].form} depth); simulated: {described}")
    print(f"simulated side: {side.side} ({side.why})")
    where = (f"the {len(real)} --real frame(s) ({against['resampled_over']} resampled)"
             if args.against == "frames" else
             f"the built-in Kinect v1 references ({against['resampled_over']} resampled)")
    print("\n".join(table_lines(summarise(real_sigs), summarise(sim_sigs), sensor.name, ranges, where)))
    print(f"verdict rests on: {', '.join(against['frames'])}; rule: {against['rule']}")
    json_path, png_path = write_outputs(args.out, report, figure_png(real, sim, sensor.name,
                                                                real_images=not args.no_real_images))
    print(f"wrote {json_path} and {png_path} ({time.perf_counter() - start:.0f} s)")
    return 0


# ---------------------------------------------------------------------------------------------
# --fit


def split_holdout(frames: list[MeasuredFrame], holdout: str | None) -> tuple[list, list, str]:
    """(fitted frames, held-out frames, the rule in words): the frames of BOP scene
    ``holdout``; without it the last scene when the frames come from two or more, else every
    second frame (frames of one scene are not independent: said in the rule)."""
    scenes = [str(f.metadata.get("scene")) for f in frames]
    if holdout is not None:
        if holdout not in scenes:
            raise ValueError(f"--holdout {holdout}: no real frame of that scene; the frames read "
                             f"come from {sorted(set(scenes))}")
        if set(scenes) == {holdout}:
            raise ValueError(f"--holdout {holdout}: every real frame read is of that scene, none "
                             "is left to fit on")
        rule = f"scene {holdout} held out"
    elif len(set(scenes)) >= 2 and None not in [f.metadata.get("scene") for f in frames]:
        holdout = sorted(set(scenes))[-1]
        rule = f"scene {holdout} held out (the last scene)"
    else:
        if len(frames) < 2:
            raise ValueError("--fit needs at least 2 real frames (some to fit on, some held out); "
                             f"got {len(frames)}: raise --max-real")
        keep = [f for i, f in enumerate(frames) if i % 2 == 0]
        held = [f for i, f in enumerate(frames) if i % 2 == 1]
        return keep, held, "every second frame held out (frames of one scene: not independent)"
    return ([f for f, s in zip(frames, scenes, strict=True) if s != holdout],
            [f for f, s in zip(frames, scenes, strict=True) if s == holdout], rule)


def _profile_path(out: Path) -> Path:
    if out.suffix.lower() != ".json" or out.is_dir():
        raise ValueError(f"--out {out}: with --fit, --out names the profile file to write (FILE.json)")
    return out


def _stages_of(values: dict) -> dict:
    stages: dict = {}
    for key, value in values.items():
        stage, param = key.split(".", 1)
        entry = stages.setdefault(stage, {})
        if param == "enabled":
            entry["enabled"] = bool(value)
        else:
            entry.setdefault("params", {})[param] = float(value)
    return stages


def _described_held(side: SimSide) -> str:
    """What the held-out frames' simulated values come from, in words."""
    if side.side == "twins":
        return "the held-out frames' own twins, through the sensor before and after the fit"
    return "the command's own scenes (the views fitted on), through the sensor before and after the fit"


def _fit_sides(args, plan: SimulationPlan, side: SimSide, real, fitted_on, held_out):
    """(objective's evaluation: sensor -> summary over the fitted side, the held-out
    judgement: sensor -> summary, the simulated views in words, the simulation's record).

    Twins: the twins of every real frame read rendered once (ideal passes), the fitted
    frames' twins fitted on, the held-out frames' twins judged; scenes: the command's views
    rendered once, both fitted on and judged."""
    sensor = plan.sensor_config()

    def summary(frames):
        return summarise([signatures(f, args.projector_side) for f in frames])

    if side.side == "twins":
        views = twin_ideals(real, side, **_twin_settings(args, plan))
        by_frame = dict(zip(map(id, real), views, strict=True))
        fit_views = [by_frame[id(f)] for f in fitted_on]
        hold_views = [by_frame[id(f)] for f in held_out]
        return (lambda c: summary(twin_measured(fit_views, c)),
                lambda c: summary(twin_measured(hold_views, c)),
                f"{len(views)} twin(s) rendered once ({len(fit_views)} fitted on, "
                f"{len(hold_views)} held out)",
                {"side": "twins", "sensor": plan.sensor, "seed": args.seed, "id_map": args.id_map,
                 "ycb_root": plan.ycb_root})
    registered = real[0].form == "registered"
    views = ideal_views(plan, simulation_intrinsics(real[0]) or sensor.rgb_intrinsics)

    def evaluate(candidate):
        return summary(chain_frames(views, candidate, registered))

    return (evaluate, evaluate, f"{len(views)} simulated view(s) rendered once",
            {k: v for k, v in dataclasses.asdict(plan).items() if k != "profile"})


def run_fit(args, start: float) -> int:
    """``ycbgap realism --fit``: fit, judge the held-out frames before and after, write the
    profile and its report."""
    out = _profile_path(args.out)
    if args.sim is not None:
        raise ValueError("--fit renders its own simulated frames; --sim cannot be fitted (give one of them)")
    plan = _plan(args)
    sensor = plan.sensor_config()
    space = fit_space(sensor)
    if not space:
        raise ValueError(f"--sensor {sensor.name}: none of its stages is in the fit space {list(FIT_SPACE)}")
    intrinsics = parse_intrinsics(args.intrinsics) if args.intrinsics else None
    real = real_frames(args.real, intrinsics, args.depth_scale, args.max_real)
    fitted_on, held_out, rule = split_holdout(real, args.holdout)
    sigs = {id(f): signatures(f, args.projector_side) for f in real}
    fit_rows, hold_rows = [sigs[id(f)] for f in fitted_on], [sigs[id(f)] for f in held_out]
    fit_ranges = frame_ranges(fit_rows, resampling_groups(fitted_on)[0], KEYS)
    hold_ranges = frame_ranges(hold_rows, resampling_groups(held_out)[0], KEYS)
    side = choose_side(args.sim_side, args.real)
    evaluate, judged, described, simulation = _fit_sides(args, plan, side, real, fitted_on, held_out)
    print(f"fitting {len(space)} parameter(s) of {sensor.name} on {len(fitted_on)} real frame(s); "
          f"{rule}; simulated side: {side.side} ({side.why}); {described}", file=sys.stderr)
    result = coordinate_fit(sensor, space, evaluate, fit_ranges)
    before, after = judged(sensor), judged(result.sensor)
    bounds = {p.key: [p.low, p.high] for p in space if not p.switch}
    provenance = {
        "real": str(args.real), "fitted_on": [f.name for f in fitted_on],
        "held_out": [f.name for f in held_out], "split": rule,
        "bounds": bounds, "start": result.start,
        "objective": ("mean over the signatures of the parameter's chain (colour or depth) of "
                      "((sim median - middle of the fitted frames' widened range) / its half-width)^2; "
                      "ranges: " + tolerance_rule()),
        "objective_before": result.objective_before, "objective_after": result.objective_after,
        "evaluations": result.evaluations, "seed": args.seed,
        "simulated_side": side.to_json(), "simulation": simulation,
        "held_out_verdicts": {"before": verdict_counts(before, hold_ranges),
                              "after": verdict_counts(after, hold_ranges)},
        "profile_of": str(args.sensor_profile) if args.sensor_profile else None}
    profile = SensorProfile(sensor.name, _merged_stages(sensor_profile(args), result.values),
                            json_ready(provenance))
    write_profile(profile, out)
    report = {"profile": profile.to_dict(), "trials": result.trials,
              "held_out": {"frames": [f.name for f in held_out], "judged_on": _described_held(side),
                           "ranges": {k: None if r is None else dataclasses.asdict(r)
                                      for k, r in hold_ranges.items()},
                           "before": before, "after": after}}
    fit_json = atomic_write_bytes(out.with_name(out.stem + ".fit.json"), dumps(json_ready(report)).encode())
    _print_fit(result, bounds, rule, held_out, hold_rows, after, hold_ranges, provenance, sensor.name)
    print(f"wrote {out} and {fit_json} ({time.perf_counter() - start:.0f} s)")
    return 0


def _merged_stages(start_profile: SensorProfile | None, values: dict) -> dict:
    """The profile's stages: those of the profile the fit started from, the fitted values
    merged in."""
    stages = dict(start_profile.stages) if start_profile else {}
    for name, entry in _stages_of(values).items():
        merged = dict(stages.get(name, {}))
        if "params" in entry:
            merged["params"] = {**merged.get("params", {}), **entry["params"]}
        if "enabled" in entry:
            merged["enabled"] = entry["enabled"]
        stages[name] = merged
    return stages


def _print_fit(result, bounds, rule, held_out, hold_rows, after, hold_ranges, provenance, name) -> None:
    """The fitted values, the objective, and the held-out frames' table."""
    for key, first in result.start.items():
        value = result.values.get(key, "its default")
        print(f"  {key}: {'its default' if first is None else first} -> {value}  "
              f"(bounds {bounds.get(key, 'on/off')})")
    print(f"objective on the fitted frames: {result.objective_before:.3g} -> {result.objective_after:.3g} "
          f"({result.evaluations} chain runs)")
    print(f"held out ({rule}): {', '.join(f.name for f in held_out)}")
    print("\n".join(table_lines(summarise(hold_rows), after, f"{name} fitted", hold_ranges,
                                f"the {len(held_out)} held-out frame(s)")))
    counts = [sum(v == "ok" for v in provenance["held_out_verdicts"][w].values()) for w in ("before", "after")]
    print(f"held-out verdicts inside: {counts[0]}/{len(KEYS)} before the fit, {counts[1]}/{len(KEYS)} after")
