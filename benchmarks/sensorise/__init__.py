"""``ycbgap sensorise``: a sensor's artefacts on RGB-D frames ycbgap did not render.

An RGB-D dataset (BOP, BlenderProc's ``train_pbr`` included; TUM or Open3D folders; NumPy
files: :mod:`.readers`) goes through a sensor's chains frame by frame (the transform:
:mod:`.transform`) into a BOP set with the sensor's depth, colour, intrinsics and a per-pixel
validity, the ground truth carried over (:mod:`.writer`), and a manifest like
``ycbgap dataset``'s (:mod:`.manifest`: resumable, ``--verify``); :mod:`.run` streams the
frames to the dataset's back ends. See ``benchmarks/sensorise/README.md``.
"""

from .manifest import VerifyReport, read_manifest, verify
from .readers import FrameRef, InputFrame, open_input
from .run import SensoriseSummary, sensorise_dataset
from .transform import SENSORS, frame_seed, sensor_range_m

__all__ = ["SENSORS", "FrameRef", "InputFrame", "SensoriseSummary", "VerifyReport",
           "frame_seed", "open_input", "read_manifest", "sensor_range_m", "sensorise_dataset",
           "verify"]
