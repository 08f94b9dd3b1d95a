"""RGB-D rendering of simulated scenes through sensor models (pyrender, headless EGL).

Entry points:

- :func:`render_sensor_scene` is ``ycbgap scene --sensor``: rig views of a settled scene
  through a named sensor (``ycb_rig``, ``kinect_v1``, ``kinect_v2``, ``xtion``), written as a BOP scene
  with ``preview.png``.
- :func:`render_views` renders given cameras (returns the Frames, optionally writes them).
- :func:`scene_from_settled` adapts a :class:`sim.scene.SettledScene` for the renderer.
- :func:`default_cameras` gives each sensor's rig views.
- :func:`kinect_v1_depth_chain` applies the Kinect v1 depth chain to a uint16 depth PNG.
- :func:`sensorise` runs a sensor's depth and colour chains on a frame given as arrays
  (colour, depth in metres, a 3x3 ``K``), returning a :class:`SensorisedFrame`.
- :mod:`render.bop` reads and writes BOP scenes (:func:`write_bop_scene`,
  :func:`read_bop_scene`, :func:`load_bop_frame`; :func:`render.loaders.load_bop` for BOP
  datasets from elsewhere).
- :class:`Frame` is one view with its ground truth; :class:`SensorConfig` a sensor with
  switchable stages (:func:`get_sensor`, :data:`SENSORS`).

pyrender is imported only when a renderer is made.
"""

from render.bop import (
    BopFrame,
    load_bop_frame,
    read_bop_scene,
    scene_path,
    to_uint16_mm,
    write_bop_scene,
)
from render.cameras import default_cameras
from render.colour.checker import checker_prop
from render.colour.pipeline import simulate_colour
from render.depth_png import kinect_v1_depth_chain
from render.frame import Frame
from render.lighting import Light, Lighting, get_lighting
from render.scene import RenderObject, RenderScene, scene_from_settled
from render.sensorise import SensorisedFrame, sensorise
from render.sensors import (
    EFFECT_STAGES,
    SENSORS,
    SensorConfig,
    get_sensor,
    simulate_depth,
    with_effects,
)
from render.stages import StageConfig
from render.views import render_frame, render_sensor_scene, render_views

__all__ = [
    "BopFrame", "EFFECT_STAGES", "Frame", "Light", "Lighting", "RenderObject", "RenderScene",
    "SENSORS", "SensorConfig", "SensorisedFrame", "StageConfig", "checker_prop",
    "default_cameras", "get_lighting", "get_sensor", "kinect_v1_depth_chain", "load_bop_frame",
    "read_bop_scene", "render_frame", "render_sensor_scene", "render_views", "scene_from_settled",
    "scene_path", "sensorise", "simulate_colour", "simulate_depth", "to_uint16_mm", "with_effects",
    "write_bop_scene",
]
