"""The manifest of a sensorised set (``<out>/manifest.json``), resuming and ``--verify``.

The manifest holds the run's configuration (sensor, seed, input kind, transform) and its
hash, the input it read, the number of frames, and per frame (``<split>/<scene>/<image>``)
its input key, seed, the content hash of its files, their number and bytes and the package
versions: nothing that differs between runs (no timestamps, worker counts or timings), so two
runs of one input, sensor and seed give the same manifest byte for byte. The frames on disk
are the truth: a frame is done when its JSON record is there (:mod:`.writer`); the manifest
caches their hashes.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

from sim.serialize import dumps, read_json, write_json
from sim.versions import versions

from .writer import FRAME_JSON, done_frames, frame_hash, scene_documents

FORMAT = "ycbgap-sensorise/1"
MANIFEST = "manifest.json"
CONFIG_KEYS = ("input_kind", "seed", "sensor", "transform")
RECORD_TYPES = {"key": str, "seed": int, "content_hash": str, "files": int, "bytes": int,
                "versions": dict}
MANIFEST_TYPES = {"format": str, "config": dict, "config_hash": str, "input": str,
                  "count": int, "frames": dict}


def run_config(sensor: str, seed: int, input_kind: str, transform: str) -> dict:
    """The configuration a set is made of (what its frames depend on besides the input)."""
    return {"input_kind": input_kind, "seed": int(seed), "sensor": sensor, "transform": transform}


def config_hash(config: dict) -> str:
    """SHA-256 of the configuration's JSON text."""
    return hashlib.sha256(dumps(config).encode("utf-8")).hexdigest()


def read_manifest(out: str | os.PathLike) -> dict | None:
    """The manifest of ``out``, None when there is none.

    Raises
    ------
    ValueError
        Naming the file and the first key that is missing or of the wrong type.
    """
    path = Path(out) / MANIFEST
    if not path.exists():
        return None
    data = read_json(path)
    problem = _problem(data)
    if problem is not None:
        raise ValueError(f"{path} is not a valid ycbgap sensorise manifest ({FORMAT}): {problem}")
    return data


def _wrong(value, kind) -> bool:
    return not isinstance(value, kind) or isinstance(value, bool)


def _problem(data) -> str | None:
    if not isinstance(data, dict):
        return f"expected a JSON object, got {type(data).__name__}"
    if data.get("format") != FORMAT:
        return f"format: expected {FORMAT!r}, got {data.get('format')!r:.60}"
    for key, kind in MANIFEST_TYPES.items():
        if _wrong(data.get(key), kind):
            return f"{key}: expected a {kind.__name__}, got {data.get(key)!r:.60}"
    if sorted(data["config"]) != sorted(CONFIG_KEYS):
        return f"config: expected the keys {list(CONFIG_KEYS)}, got {sorted(data['config'])}"
    if config_hash(data["config"]) != data["config_hash"]:
        return "config does not hash to config_hash (the file was edited)"
    for name, record in data["frames"].items():
        if not isinstance(record, dict):
            return f"frames.{name}: expected an object, got {record!r:.60}"
        for key, kind in RECORD_TYPES.items():
            if _wrong(record.get(key), kind):
                return f"frames.{name}.{key}: expected a {kind.__name__}, got {record.get(key)!r:.60}"
    return None


def write_manifest(out: Path, config: dict, input_path: str, count: int,
                   records: dict[str, dict]) -> Path:
    """Atomically write the manifest of ``records`` (frame name -> record), sorted."""
    return write_json(out / MANIFEST, {
        "format": FORMAT, "config": config, "config_hash": config_hash(config),
        "input": input_path, "count": int(count),
        "frames": {k: {f: records[k][f] for f in RECORD_TYPES} for k in sorted(records)}})


def scene_folders(out: Path) -> list[Path]:
    """Every ``<out>/<split>/<scene:06d>`` folder holding sensorised frames."""
    return sorted(scene for split in sorted(out.iterdir()) if split.is_dir()
                  and not split.name.startswith(".") for scene in sorted(split.iterdir())
                  if scene.is_dir() and (scene / Path(FRAME_JSON).parent).is_dir())


def frame_name(scene: Path, im: int) -> str:
    return f"{scene.parent.name}/{scene.name}/{im:06d}"


def existing_records(out: Path, manifest: dict | None) -> dict[str, dict]:
    """Records of the frames whole in ``out``: the manifest's, and for a frame it misses (a
    run stopped before it recorded it) one made by hashing its files again."""
    known = {} if manifest is None else manifest["frames"]
    records, here = {}, None
    if not out.is_dir():
        return records
    for scene in scene_folders(out):
        for im in done_frames(scene):
            name = frame_name(scene, im)
            if name in known:
                records[name] = known[name]
                continue
            own = read_json(scene / FRAME_JSON.format(im=im))
            digest, files, size = frame_hash(scene, im)
            here = here or versions()
            records[name] = {"key": own["key"], "seed": own["seed"], "content_hash": digest,
                             "files": files, "bytes": size, "versions": here}
    return records


@dataclass(frozen=True)
class VerifyReport:
    """Re-hashing a set against its manifest: frame names, and scene folders whose BOP JSON
    files differ from what their frames give."""

    ok: tuple[str, ...]
    missing: tuple[str, ...]
    corrupt: tuple[str, ...]
    unrecorded: tuple[str, ...]
    stale_scenes: tuple[str, ...]
    count: int

    @property
    def good(self) -> bool:
        """Every frame of the input there and matching, every scene file up to date."""
        return (len(self.ok) == self.count and not self.missing and not self.corrupt
                and not self.unrecorded and not self.stale_scenes)


def verify(out: str | os.PathLike) -> VerifyReport:
    """Re-hash every frame of the set ``out`` against its manifest.

    Raises
    ------
    FileNotFoundError, ValueError
        When there is no manifest, or it is damaged.
    """
    out = Path(out)
    manifest = read_manifest(out)
    if manifest is None:
        raise FileNotFoundError(f"no ycbgap sensorise manifest in {out} ({MANIFEST})")
    frames = manifest["frames"]
    ok, missing, corrupt, stale = [], [], [], []
    on_disk = set()
    for scene in scene_folders(out):
        on_disk |= {frame_name(scene, im) for im in done_frames(scene)}
        documents = scene_documents(scene)
        if any(not (scene / n).is_file() or read_json(scene / n) != d for n, d in documents.items()):
            stale.append(f"{scene.parent.name}/{scene.name}")
    for name, record in sorted(frames.items()):
        if name not in on_disk:
            missing.append(name)
            continue
        split, scene, im = name.split("/")
        try:
            digest = frame_hash(out / split / scene, int(im))[0]
        except (OSError, ValueError):
            digest = None
        (ok if digest == record["content_hash"] else corrupt).append(name)
    unrecorded = sorted(on_disk - set(frames))
    return VerifyReport(tuple(ok), tuple(missing), tuple(corrupt), tuple(unrecorded),
                        tuple(stale), manifest["count"])
