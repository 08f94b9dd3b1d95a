"""Real RGB-D data in: loaders that yield the same :class:`render.frame.Frame` objects the
renderer produces, so recognition and the study take real images unchanged.

- :func:`load_berkeley_rgbd` / :func:`berkeley_frame`: the YCB ``berkeley_rgbd`` capture of one
  object (five Carmine + DSLR pairs on a turntable), depth registered into the colour camera
  as the official YCB tools do.
- :func:`load_rgbd_folder`: a plain folder of colour images, 16-bit depth PNGs and an
  intrinsics JSON (Open3D and TUM RGB-D layouts); :func:`rgbd_folder_names` lists its frames
  without opening an image, :func:`rgbd_folder_size` gives its image size;
  :class:`RgbdFolder` lists one once and reads its frames by name.
- What every loader checks where it reads lives beside this package, so :mod:`render.bop`
  shares it: :mod:`render.image_file` (regular files, a size cap, one named error per
  unreadable image, binary masks) and :mod:`render.depth_units` (depth scales, plausible
  depth).
- :func:`load_bop`: a BOP dataset split (real YCB-Video in BOP form, for instance), from
  :mod:`render.bop`, the one BOP reader and writer.
"""

from render.bop import load_bop, load_bop_scene
from render.loaders.berkeley import berkeley_frame, filter_discontinuities, load_berkeley_rgbd
from render.loaders.rgbd_folder import (
    RgbdFolder,
    load_rgbd_folder,
    read_intrinsics_json,
    rgbd_folder_names,
    rgbd_folder_size,
)

__all__ = ["RgbdFolder", "berkeley_frame", "filter_discontinuities", "load_berkeley_rgbd", "load_bop",
           "load_bop_scene", "load_rgbd_folder", "read_intrinsics_json", "rgbd_folder_names",
           "rgbd_folder_size"]
