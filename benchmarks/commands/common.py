"""Arguments and helpers shared by several subcommands."""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

from render.sensor_profile import SensorProfile, load_profile
from render.sensors import SensorConfig, get_sensor
from sim.ycb import ALLOW_UNTEXTURED_ENV


def add_ycb_root(parser: argparse.ArgumentParser) -> None:
    """``--ycb-root DIR``: real meshes; without it the built-in stand-ins serve."""
    parser.add_argument(
        "--ycb-root", type=Path, default=None, metavar="DIR",
        help="YCB root in the google_16k layout (<id>_<name>/google_16k/textured.obj); "
             "without it, procedural stand-ins serve (no downloads)")
    add_allow_untextured(parser)


class _AllowUntextured(argparse.Action):
    """Sets ``$YCBGAP_ALLOW_UNTEXTURED`` (sim.ycb reads it in this process and in every
    worker it starts)."""

    def __call__(self, parser, namespace, values, option_string=None):
        os.environ[ALLOW_UNTEXTURED_ENV] = "1"
        setattr(namespace, self.dest, True)


def add_allow_untextured(parser: argparse.ArgumentParser) -> None:
    """``--allow-untextured``: a missing or broken texture is a warning, not an error."""
    parser.add_argument(
        "--allow-untextured", action=_AllowUntextured, nargs=0, default=False,
        help="render objects whose texture is missing or does not decode in their mesh "
             "colour, with a warning naming the file (default: an error)")


def env_ycb_root() -> Path | None:
    """The YCB root named by ``$YCBGAP_YCB_ROOT``, or None."""
    value = os.environ.get("YCBGAP_YCB_ROOT")
    return Path(value) if value else None


def int_at_least(minimum: int, what: str):
    """An argparse type: an integer >= ``minimum``, described as ``what`` in errors."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected {what}, got {value}")
        return value

    return parse


def positive_float(text: str) -> float:
    """An argparse type: a finite number > 0 (scales)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {value}")
    return value


def ray_address(text: str) -> str:
    """An argparse type: where a Ray back end runs, ``auto``, ``local`` or a cluster's address
    (``ray://head:10001``, ``head:6379``): any name without spaces, not empty."""
    if not text.strip() or any(c.isspace() for c in text):
        raise argparse.ArgumentTypeError(f"expected 'auto', 'local' or a cluster address such as "
                                         f"ray://head:10001, got {text!r}")
    return text


#: argparse type: an integer >= 0 (seeds; 0 is a seed).
non_negative_int = int_at_least(0, "a non-negative integer")
#: argparse type: an integer >= 1 (counts, workers).
positive_int = int_at_least(1, "a positive integer")


def out_dir(text: str) -> Path:
    """An argparse type: a folder to write into (created later if missing).

    Refused at once, before any work: an empty name, a path that is (or lies under) an
    existing file, or a nearest existing folder this user cannot write in.
    """
    if not text or "\0" in text:
        raise argparse.ArgumentTypeError(f"expected a folder name, got {text!r}")
    path = Path(text)
    for folder in (path, *path.parents):
        if not (folder.exists() or folder.is_symlink()):
            continue
        if not folder.is_dir():
            where = "" if folder == path else f" (so {path} cannot be a folder)"
            raise argparse.ArgumentTypeError(f"{folder} exists and is not a folder{where}")
        if not os.access(folder, os.W_OK | os.X_OK):
            raise argparse.ArgumentTypeError(f"cannot write in {folder}: permission denied")
        break
    return path


#: What may stand in an output folder named after an input (a frame's name): letters,
#: digits, ".", "_" and "-"; anything else becomes "_".
FOLDER_CHARACTERS = frozenset("._-")


def folder_name(name: str, taken: set[str], reserved: tuple[str, ...] = ()) -> str:
    """A folder name for an input called ``name``, safe to join to an output folder and
    distinct from every name in ``taken`` (which it is added to).

    The rule: every character other than a letter, a digit, ".", "_" or "-" becomes "_"
    (no separator); a leading "." becomes "_" (no hidden folder, no "." or ".."); an empty
    name is "_"; a name already taken in this run or in ``reserved`` (compared case-folded,
    as a case-insensitive file system would) gets "~2", "~3", ... appended, the first that
    is free ("~" is never kept from a name, so this cannot meet another input's name).

    Parameters
    ----------
    name : str
        The input's name (a frame's file stem or time stamp).
    taken : set of str
        Case-folded folder names given out so far in this run; updated in place.
    reserved : tuple of str
        Names the output folder holds for itself (``summary.json``).

    Returns
    -------
    str
    """
    safe = "".join(c if c.isalnum() or c in FOLDER_CHARACTERS else "_" for c in str(name))
    safe = "_" + safe[1:] if safe.startswith(".") else (safe or "_")
    blocked = taken | {r.casefold() for r in reserved}
    candidate, n = safe, 1
    while candidate.casefold() in blocked:
        n += 1
        candidate = f"{safe}~{n}"
    taken.add(candidate.casefold())
    return candidate


def add_sensor_profile(parser: argparse.ArgumentParser) -> None:
    """``--sensor-profile FILE``: a fitted sensor (render/sensor_profile.py) in place of a
    registered one."""
    parser.add_argument(
        "--sensor-profile", type=Path, default=None, metavar="FILE",
        help="a sensor profile (JSON, as `ycbgap realism --fit` writes): its base sensor with "
             "the profile's stage switches and parameters; --sensor, if given, must name the "
             "same base")


def sensor_profile(args) -> SensorProfile | None:
    """The checked profile ``--sensor-profile`` names (None without one); a ``--sensor``
    naming another sensor than its base is refused."""
    path = getattr(args, "sensor_profile", None)
    if path is None:
        return None
    profile = load_profile(path)
    named = getattr(args, "sensor", None)
    if named is not None and named != profile.base:
        raise ValueError(f"--sensor {named} and --sensor-profile {path} (a {profile.base} "
                         f"profile) name different sensors; give one of them")
    return profile


def chosen_sensor(args, default: str | None = None) -> str | SensorConfig | None:
    """The sensor a command renders through: the ``--sensor-profile``'s sensor (a
    SensorConfig, its base's name kept), else the ``--sensor`` name, else ``default``."""
    profile = sensor_profile(args)
    if profile is not None:
        return profile.sensor()
    return getattr(args, "sensor", None) or default


def dataset_with_profile(config, args):
    """A dataset configuration with the ``--sensor-profile`` in its ``sensor_profiles`` (data
    that travels to every worker and into the manifest); the profile's base must be one of
    the configuration's sensors."""
    profile = sensor_profile(args)
    if profile is None:
        return config
    if profile.base not in config.sensors:
        raise ValueError(f"--sensor-profile {args.sensor_profile}: a {profile.base} profile; the "
                         f"configuration's sensors are {list(config.sensors)}")
    profiles = {**config.sensor_profiles, profile.base: profile.to_dict()}
    return type(config).from_json({**config.to_json(), "sensor_profiles": profiles})


def study_with_profile(config, args):
    """A study configuration with the ``--sensor-profile``'s stage parameters merged into
    its ``sensor_params`` for the profile's base (data, as every worker and the report see
    it); a profile that switches a stage away from the base sensor's setting is refused (a
    study carries parameters, not switches)."""
    profile = sensor_profile(args)
    if profile is None:
        return config
    if profile.base not in config.s2_sensors:
        raise ValueError(f"--sensor-profile {args.sensor_profile}: a {profile.base} profile; the "
                         f"study's scenario-2 sensors are {list(config.s2_sensors)}")
    base = get_sensor(profile.base)
    switched = sorted(n for n, e in profile.stages.items() if "enabled" in e and e["enabled"] != base.enabled(n))
    if switched:
        raise ValueError(f"--sensor-profile {args.sensor_profile}: the study carries stage "
                         f"parameters only; this profile switches {switched} of {profile.base}")
    params = {n: dict(e["params"]) for n, e in profile.stages.items() if e.get("params")}
    own = {**config.sensor_params.get(profile.base, {})}
    for stage, values in params.items():
        own[stage] = {**own.get(stage, {}), **values}
    return config.replace(sensor_params={**config.sensor_params, profile.base: own})
