"""The dataset configuration: validation naming every bad key, TOML = YAML, stable hashes."""

from __future__ import annotations

import pytest

from benchmarks.dataset import DatasetConfig, config_hash, hash_scene_dir, load_config, parse_config
from benchmarks.dataset.hashing import hash_contents, hash_files

TOML = """
count = 5
seed = 0
sensors = ["kinect_v1", "kinect_v2"]
lights = ["lab"]
[objects]
pool = ["apple", "013_apple", "mustard_bottle"]
min = 1
max = 2
[table]
size_m = [1.0, 0.7]
[rig]
kind = "tripod"
views = 2
distance_range_m = [0.9, 1.1]
[image]
scale = 0.25
[switches]
jpeg = false
"""

YAML = """
count: 5
seed: 0
sensors: [kinect_v1, kinect_v2]
lights: [lab]
objects: {pool: [apple, 013_apple, mustard_bottle], min: 1, max: 2}
table: {size_m: [1.0, 0.7]}
rig: {kind: tripod, views: 2, distance_range_m: [0.9, 1.1]}
image: {scale: 0.25}
switches: {jpeg: false}
"""


def test_toml_and_yaml_mean_the_same_dataset(tmp_path):
    (tmp_path / "a.toml").write_text(TOML)
    (tmp_path / "a.yaml").write_text(YAML)
    a, b = load_config(tmp_path / "a.toml"), load_config(tmp_path / "a.yaml")
    assert a == b and config_hash(a) == config_hash(b)
    assert a.rig.params == {"distance_range_m": [0.9, 1.1]} and a.image_scale == 0.25
    assert DatasetConfig.from_json(a.to_json()) == a


def test_defaults_hash_like_explicit_values():
    bare = parse_config({"count": 3})
    explicit = parse_config({"count": 3, "seed": 0, "split": "train", "sensors": ["kinect_v1"],
                             "objects": {"min": 1, "max": 3}, "rig": {"kind": "tripod", "views": 1},
                             "image": {"scale": 1.0}})
    assert config_hash(bare) == config_hash(explicit)
    assert config_hash(bare) != config_hash(parse_config({"count": 3, "seed": 1}))


def test_every_bad_key_and_value_is_named():
    with pytest.raises(ValueError) as info:
        parse_config({"count": 0, "seed": -1, "colour": 1, "sensors": ["kinect_v9"],
                      "lights": ["disco"], "objects": {"min": 3, "max": 2, "size": 1},
                      "rig": {"kind": "drone"}, "image": {"scale": 2},
                      "switches": {"jpeg": "no"}})
    message = str(info.value)
    for expected in ("count: expected an integer in 1..1000000, got 0",
                     "seed: expected an integer >= 0",
                     "colour: unknown key", "sensors: expected names among", "'kinect_v9'",
                     "lights: expected names among", "objects.max: expected an integer >= "
                     "objects.min (3), got 2", "objects.size: unknown key", "rig.kind: expected one of",
                     "image.scale: expected a number in [0.05, 1], got 2",
                     "switches.jpeg: expected true or false, got 'no'"):
        assert expected in message, expected
    assert message.startswith("10 problem(s)")


def test_scene_contents_are_checked_before_any_work():
    with pytest.raises(ValueError, match="objects.pool: unknown object class 'unicorn'"):
        parse_config({"count": 1, "objects": {"pool": ["unicorn"]}})
    with pytest.raises(ValueError, match="objects.max: objects must be between 1 and"):
        parse_config({"count": 1, "objects": {"max": 500}})
    with pytest.raises(ValueError, match="switches: unknown stage"):
        parse_config({"count": 1, "switches": {"warp_drive": True}})
    with pytest.raises(ValueError, match="table: .*size_m"):
        parse_config({"count": 1, "table": {"size_m": [-1, 1]}})
    with pytest.raises(ValueError, match="rig: .*tilt_deg"):
        parse_config({"count": 1, "rig": {"tilt_deg": 95}})
    with pytest.raises(ValueError, match="objects.max: expected 1 with rig.kind 'turntable'"):
        parse_config({"count": 1, "rig": {"kind": "turntable"}, "objects": {"max": 2}})
    with pytest.raises(ValueError, match="count: missing"):
        parse_config({})


def test_file_errors_name_the_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("count = [")
    with pytest.raises(ValueError, match="bad.toml: not valid TOML"):
        load_config(bad)
    (tmp_path / "c.ini").write_text("x")
    with pytest.raises(ValueError, match="must be .toml"):
        load_config(tmp_path / "c.ini")
    (tmp_path / "d.yaml").write_text("count: 0\n")
    with pytest.raises(ValueError, match=r"d.yaml: 1 problem\(s\)"):
        load_config(tmp_path / "d.yaml")


def test_content_hash_sees_every_change(tmp_path):
    (tmp_path / "rgb").mkdir()
    (tmp_path / "rgb" / "a.png").write_bytes(b"abc")
    (tmp_path / "b.json").write_bytes(b"{}")
    base, files, size = hash_scene_dir(tmp_path)
    assert (files, size) == (2, 5)
    (tmp_path / "b.json").write_bytes(b"{ }")
    assert hash_scene_dir(tmp_path)[0] != base
    (tmp_path / "b.json").write_bytes(b"{}")
    assert hash_scene_dir(tmp_path)[0] == base
    (tmp_path / "rgb" / "a.png").rename(tmp_path / "rgb" / "c.png")
    assert hash_scene_dir(tmp_path)[0] != base


def test_content_hash_of_bytes_in_memory_is_that_of_the_files(tmp_path):
    files = {"rgb/a.png": b"abc", "b.json": b"{}", "depth/000001.png": bytes(range(256)) * 9}
    for name, data in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_bytes(data)
    assert hash_contents(files) == hash_scene_dir(tmp_path) == hash_files(tmp_path, list(files))
