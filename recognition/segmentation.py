"""The paper's Algorithm 1: point-cloud processing and table-top object segmentation.

Steps (line numbers of Algorithm 1): remove invalid points (2); random downsample keeping a
fraction alpha (3); keep points inside the work-space box b (4); rotate by R (5); fit the table
plane with MSAC (6-7); rotate so that y is the plane normal (8); remove the table with a height
histogram (9); denoise twice (10-11); cluster occupied cells of the XOZ plane (12).

Choices where the paper is silent (each a parameter of `SegmentationParams`):

- box ``b``: centre (0, 0, 1) m and size (0.6, 0.8, 1.0) m in the camera frame, the authors'
  code's Kinect values (facts.md); ``None`` keeps everything.
- the plane prior (normal within 5 degrees of +y after R) is on by default, as in the
  authors' code.
- the fitted plane is refined by least squares on its MSAC inliers.
- after levelling the table sits at y = 0 (a translation; heights are then above the table).
- the histogram peak is searched over all bins (the code: lowest 100 bins, ``peak_search_bins``)
  and every point below peak + offset is removed.
- clusters are kept when they have at least ``min_points`` points (100); ``keep_rule =
  "authors"`` applies the code's rule instead (floor(log10 points) > floor(log10 cells) and
  at least 500 points).
- pixel masks (for scoring and overlays) come from "mask completion", an extension: it
  never changes the points of the paper's clusters (what the features use), only the
  masks; it may add objects the denoise removed whole (flagged ``recovered``), and it may
  find that several clusters are one object (steps 7 and 8: an object's points are then
  those of all its clusters). ``mask_completion=False`` keeps step 5 only, on each
  cluster's own cells: the paper's objects exactly.

  1. Regions: the 8-connected regions of the XOZ cells holding the points before denoising
     or any full-resolution pixel above the table cut (the paper's clustering applied to
     the fuller cloud). A region holding one kept cluster is its footprint; a region
     holding several is shared by growing each by up to ``mask_dilation_cells`` (5) cells.
     Sharing a region does not merge clusters: objects 2 cm apart fall into adjacent 1 cm
     cells of the fuller cloud, and only the denoised clusters keep them apart.
  2. Recovery: the statistical filter's threshold is global, so a small object far from
     the camera (sparse points: the white ball at the far edge of the table) loses every
     point to it while near objects keep theirs. A region holding no kept cluster, passing
     the keep rule with its points before denoising, and of whose points the denoise
     removed more than half, is reported as an object with those points.
  3. Below the cut: a region of cells holding at least ``mask_cell_pixels`` (2)
     full-resolution pixels above the noise height (below) that holds exactly one object
     is added to its footprint: the body of a bowl below its rim, under the 3 cm cut.
     Such a region holding several objects merges them only when it has at least
     ``mask_merge_cells`` (10) cells more than a cell away from all their footprints (a
     body below the cut that joins them, which the 8-connectivity of the cells above the
     noise height implies); else it is left out.
  4. Holes: each footprint's holes in the grid are filled.
  5. Pixels: every valid pixel in the box whose cell is in a footprint and whose height
     above the table's histogram peak exceeds max(``mask_min_height`` (5 mm),
     ``mask_noise_sigmas`` (3) x the table's depth noise) joins that mask; the noise is the
     robust (1.4826 MAD) spread of the heights within ``table_offset`` of the peak, measured
     on each frame (Kinect quantisation grows with distance).
  6. Pixels without depth (``mask_fill_invalid``): registration and sensor dropouts leave
     13-50% of an object's visible pixels without depth (a band at silhouettes, faces at
     grazing angles, the depth camera's shadow). A mask takes those it encloses, then grows
     into them by colour (`_fill_invalid`: ``mask_fill_px`` 12 steps at 640 px width,
     ``mask_colour_tol`` 60 RGB units from the colour just inside the mask, competing with
     the valid non-object pixels so the shadow on the table stays table).

  7. Surfaces (``mask_join_pairs``): the denoise strips the sparse points of a face seen at
     a grazing angle (the side of a box), and what is left of it can be a cluster of its
     own a cell or two from the rest. Two objects whose masks meet in the image with at
     least ``mask_join_pairs`` (8) pixel pairs across the border whose points are within
     ``mask_join_dist`` (1 cm) in 3-D are one surface, so one object: two objects apart
     meet in the image only where one hides the other, with a jump in depth of at least
     their distance (measured: 13-117 such pairs between the parts of one box, none between
     two objects).
  8. Rims (``mask_rims``, `recognition.rims`): seen from above, a bowl's wall above the cut
     is a ring in the XOZ plane; where the wall turns away at the sides of its silhouette
     the sensor returns little depth, and the ring falls apart into the outer wall in front
     and the inner wall beyond the rim. Two objects whose points lie on one circle (radius
     at most ``mask_rim_max_radius`` (15 cm); at least ``mask_rim_share`` (90%) of each
     one's points within ``mask_rim_band`` (1 cm) of it; covering together at least
     ``mask_rim_cover`` (25%) of its 10-degree sectors without sharing many) and whose
     masks touch in the image (within ``mask_rim_gap_px``, 6 px at 640 px width) are one
     object, which takes the cells inside its rim. A ball, a can or a box fills a disc or a
     rectangle of the XOZ plane, of which a 2 cm band holds at most about 40%. The merged
     object's points are those of all its clusters.
  9. Floors: each mask takes the valid pixels it encloses in the image (after a 3 px
     closing) whose points lie over its own footprint (the convex hull of its cells), at
     any height (a bowl's floor, seen inside the rim at the table's height), and the pixels
     without depth it encloses.
  10. Edges (``mask_refine_px``): a structured-light depth edge lies a few pixels off the
     colour edge (the correlation window and lateral noise spread a foreground object's
     depth over the background beside it). Within ``mask_refine_px`` (2 px at 640 px
     width) of its silhouette a pixel joins or leaves a mask when its colour is nearer, by
     ``mask_refine_margin`` (10 RGB units), the mean colour of the mask's core nearby than
     that of the free pixels outside nearby, or the other way round (2 chosen of 0-8 on
     the rendered scenes of ``ycbgap bench recognition``, and checked on scenes of other
     seeds).

  Known limits (rendered 5-object arranged scenes, ``ycbgap bench recognition``): an
  object hidden from the depth camera (a few valid pixels behind another object) cannot be
  found. A face without depth in another colour (the side of a box at a grazing angle)
  stays out of the mask.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass, field

import numpy as np

from .cloud import check_intrinsics, check_rgb, depth_to_metres
from .geometry import default_levelling, levelling_from_pose, rotation_between
from .msac import fit_plane
from .rims import rim_groups

__all__ = [
    "YCB_CROP",
    "SegmentationParams",
    "SegmentedObject",
    "Segmentation",
    "segment",
    "denoise",
]

log = logging.getLogger(__name__)


# the authors' code's crop for YCB clouds (facts.md), as SegmentationParams overrides
YCB_CROP = {"box_centre": (-0.2, -0.2, 0.75), "box_size": (0.2, 0.3, 0.3)}


@dataclass(frozen=True)
class SegmentationParams:
    """Every constant of Algorithm 1; defaults are the paper's values (see module notes).

    Attributes
    ----------
    alpha : fraction of valid points kept by the random downsampling (paper: 0.60).
    box_centre, box_size : work-space box b in the camera frame, metres; None: no crop.
    tilt_deg : the pre-rotation R, degrees about x (paper: 30); ignored with a camera pose.
    plane_threshold : MSAC inlier distance for the table, metres (paper's code: 2.5 mm).
    plane_trials : MSAC samples for the table (paper's code: 1000).
    plane_max_angle_deg : prior on the table normal around +y, degrees (code: 5); None: off.
    plane_confidence : stop MSAC early at this confidence (code: 99.9%); None: all trials.
    plane_min_share : a table plane holding less than this share of the points in the box
        is rejected (with a warning, no objects): the paper relies on the table being "the
        biggest provider of points"; 0.1 chosen. It catches a wrong R (camera tilt) whose
        prior only admits planes that cut across the table.
    plane_score_points : score table hypotheses on this many random points (None: all;
        5000 chosen: it picks the same plane, and the final inliers and the least-squares
        refinement always use every point).
    bin_size : histogram bin along y, metres (code: 1 mm).
    table_offset : height above the histogram peak removed with the table (code: 3 cm).
    peak_search_bins : search the peak among the lowest bins only (code: 100); None: all.
    denoise_neighbours : beta, neighbours of the statistical filter (paper: 75; code: 50).
    denoise_std_ratio : outlier threshold in standard deviations above the mean (paper: 1).
    denoise_passes : number of denoise operations (paper: 2).
    denoise_backend : "open3d" or "scipy" (same result; open3d is faster).
    cell_size : side of the XOZ clustering cells, metres (code: 1 cm).
    min_points : smallest cluster kept (paper silent; 100 chosen: a 5 cm ball 1 m away keeps
        about 200 points above the 3 cm table cut at alpha 0.6).
    keep_rule : "min_points" or "authors" (see module notes).
    mask_min_height : least height above the table for mask completion, metres (5 mm).
    mask_dilation_cells : cells a cluster grows into a region it shares (5 chosen: the
        statistical filter trims silhouettes and the sparse, foreshortened tops).
    mask_cell_pixels : full-resolution pixels above the noise height that make a cell part
        of an object's body below the cut (2 chosen: one stray pixel is noise).
    mask_merge_cells : cells of a region below the cut, away from every footprint, that
        merge the objects it joins (10 chosen; module notes, step 3).
    mask_fill_px : steps (pixels at 640 px width) masks grow into pixels without depth (12).
    mask_colour_tol : RGB distance (0-255) within which they grow (60 chosen: best of 40,
        60, 80 on the rendered scenes; 80 starts to merge).
    mask_noise_sigmas : mask completion takes pixels higher than
        max(mask_min_height, this many standard deviations of the table's depth noise) above
        the table (3 chosen; the noise is measured on each frame, module notes).
    mask_join_dist : 3-D distance within which two pixels across the border of two masks
        lie on one surface, metres (1 cm chosen; module notes, step 7).
    mask_join_pairs : such pixel pairs that make two objects one (8 chosen); 0: off.
    mask_refine_px : band around each silhouette moved to the colour edge, pixels at 640
        px width (2 chosen; module notes, step 10); 0: off.
    mask_refine_margin : colour distance (RGB, 0-255) by which a band pixel must be nearer
        the other side to move (10 chosen).
    mask_rims : with mask completion, join the objects that are arcs of one rim (module
        notes, step 8).
    mask_rim_max_radius : largest rim radius, metres (0.15 chosen: YCB's bowl is 8 cm).
    mask_rim_band : distance within which a point lies on the rim circle, metres (1 cm,
        one cell).
    mask_rim_share : least share of each arc's points on the circle (0.9 chosen; measured:
        the arcs of a bowl 0.97-1.0, other pairs of objects at most 0.82).
    mask_rim_cover : least share of the circle's 10-degree sectors the arcs cover together
        (0.25 chosen; measured: bowls 0.28-0.75, other pairs at most 0.19).
    mask_rim_gap_px : greatest image distance between the masks of two arcs, pixels at 640
        px width (6 chosen; measured: 1-4.2 for bowls, at least 37 for other pairs).
    mask_completion : build pixel masks from the full-resolution cloud (module notes);
        False: a mask is the valid pixels above the noise height in its cluster's own
        cells (steps 5 only).
    mask_recover : with mask completion, a region of the fuller cloud holding no kept
        cluster but at least ``min_points`` points before denoising is reported as an object
        (flagged ``recovered``): the statistical filter removes sparse, distant objects whole.
    mask_fill_invalid : with mask completion, a mask takes the pixels without valid depth
        that it encloses in the image.
    object_points : "denoised" (the paper: an object is its cluster after the two denoise
        passes) or "footprint" (the downsampled points, before denoising, that fall in the
        cluster's grown footprint: the denoise strips foreshortened top faces, which
        shrinks prism volumes).
    max_grid_cells : refuse to build a clustering grid larger than this (a clear error).
    """

    alpha: float = 0.60
    box_centre: tuple[float, float, float] | None = (0.0, 0.0, 1.0)
    box_size: tuple[float, float, float] | None = (0.6, 0.8, 1.0)
    tilt_deg: float = 30.0
    plane_threshold: float = 0.0025
    plane_trials: int = 1000
    plane_max_angle_deg: float | None = 5.0
    plane_confidence: float | None = 0.999
    plane_min_share: float = 0.1
    plane_score_points: int | None = 5000
    bin_size: float = 0.001
    table_offset: float = 0.03
    peak_search_bins: int | None = None
    denoise_neighbours: int = 75
    denoise_std_ratio: float = 1.0
    denoise_passes: int = 2
    denoise_backend: str = "open3d"
    cell_size: float = 0.01
    min_points: int = 100
    keep_rule: str = "min_points"
    mask_min_height: float = 0.005
    mask_dilation_cells: int = 5
    mask_noise_sigmas: float = 3.0
    mask_cell_pixels: int = 2
    mask_merge_cells: int = 10
    mask_fill_px: int = 12
    mask_colour_tol: float = 60.0
    mask_join_dist: float = 0.01
    mask_join_pairs: int = 8
    mask_refine_px: int = 2
    mask_refine_margin: float = 10.0
    mask_rims: bool = True
    mask_rim_max_radius: float = 0.15
    mask_rim_band: float = 0.01
    mask_rim_share: float = 0.9
    mask_rim_cover: float = 0.25
    mask_rim_gap_px: int = 6
    mask_completion: bool = True
    mask_recover: bool = True
    mask_fill_invalid: bool = True
    object_points: str = "denoised"
    max_grid_cells: int = 20_000_000

    @classmethod
    def fast(cls, **overrides) -> SegmentationParams:
        """A documented fast mode for 30 frames a second: fewer points and trials.

        alpha 0.2, table hypotheses scored on 2000 points, 300 trials, 8 denoise
        neighbours, clusters of at least 35 points (100 scaled by 0.2 / 0.6). The footprint
        masks (and so the IoU) barely change; features see fewer points.
        """
        base = dict(
            alpha=0.2, plane_trials=300, plane_score_points=2000, denoise_neighbours=8,
            min_points=35,
        )
        base.update(overrides)
        return cls(**base)

    @classmethod
    def authors_code(cls, **overrides) -> SegmentationParams:
        """The values of the authors' MATLAB code where it differs from the paper text."""
        base = dict(denoise_neighbours=50, peak_search_bins=100, keep_rule="authors")
        base.update(overrides)
        return cls(**base)

    def to_dict(self) -> dict:
        """JSON-ready dict of the parameters."""
        d = dataclasses.asdict(self)
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()}

    @classmethod
    def from_dict(cls, d: dict) -> SegmentationParams:
        """Inverse of `to_dict`; unknown keys raise ValueError."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"unknown SegmentationParams keys: {sorted(unknown)}")
        conv = {k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items()}
        return cls(**conv)

    def validate(self) -> None:
        """Raise ValueError naming the first parameter out of range."""
        if not 0.0 <= self.plane_min_share < 1.0:
            raise ValueError(f"plane_min_share must be in [0, 1), got {self.plane_min_share}")
        if not 0.0 < self.alpha <= 1.0:
            raise ValueError(f"alpha must be in (0, 1], got {self.alpha}")
        for name in ("plane_threshold", "bin_size", "cell_size", "denoise_std_ratio"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        for name in ("plane_trials", "denoise_neighbours", "min_points"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be at least 1, got {getattr(self, name)}")
        if self.denoise_passes < 0:
            raise ValueError(f"denoise_passes must be >= 0, got {self.denoise_passes}")
        if self.table_offset < 0:
            raise ValueError(f"table_offset must be >= 0, got {self.table_offset}")
        if not self.mask_noise_sigmas >= 0:
            raise ValueError(f"mask_noise_sigmas must be >= 0, got {self.mask_noise_sigmas}")
        for name in ("mask_dilation_cells", "mask_cell_pixels", "mask_merge_cells",
                     "mask_fill_px"):
            if int(getattr(self, name)) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        for name in ("mask_rim_max_radius", "mask_rim_band"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        for name in ("mask_rim_share", "mask_rim_cover"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        if not self.mask_join_dist > 0:
            raise ValueError(f"mask_join_dist must be positive, got {self.mask_join_dist}")
        for name in ("mask_join_pairs", "mask_refine_px"):
            if int(getattr(self, name)) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if not self.mask_refine_margin >= 0:
            raise ValueError(f"mask_refine_margin must be >= 0, got {self.mask_refine_margin}")
        if int(self.mask_rim_gap_px) < 0:
            raise ValueError(f"mask_rim_gap_px must be >= 0, got {self.mask_rim_gap_px}")
        if not self.mask_colour_tol >= 0:
            raise ValueError(f"mask_colour_tol must be >= 0, got {self.mask_colour_tol}")
        if self.object_points not in ("denoised", "footprint"):
            raise ValueError(
                f"object_points must be 'denoised' or 'footprint', got {self.object_points!r}"
            )
        if self.denoise_backend not in ("open3d", "scipy"):
            raise ValueError(
                f"denoise_backend must be 'open3d' or 'scipy', got {self.denoise_backend!r}"
            )
        if self.keep_rule not in ("min_points", "authors"):
            raise ValueError(f"keep_rule must be 'min_points' or 'authors', got {self.keep_rule!r}")
        if (self.box_centre is None) != (self.box_size is None):
            raise ValueError("box_centre and box_size must both be given or both be None")
        if self.box_size is not None and (
            len(self.box_size) != 3 or min(self.box_size) <= 0 or len(self.box_centre) != 3
        ):
            raise ValueError(f"box_size must be 3 positive lengths, got {self.box_size}")


@dataclass
class SegmentedObject:
    """One cluster of Algorithm 1.

    Attributes
    ----------
    points : (N, 3) float64, metres, levelled frame (y up, table at y = 0).
    colours : (N, 3) float32, 0-255 RGB of those points.
    pixels : (N,) int64 flat pixel indices (row * W + col) of those points.
    mask : (H, W) bool, the completed pixel mask (see module notes).
    recovered : True for an object the denoise had removed whole, found again by mask
        completion; its points are the downsampled ones before denoising (module notes).
    """

    points: np.ndarray
    colours: np.ndarray
    pixels: np.ndarray
    mask: np.ndarray
    recovered: bool = False


@dataclass
class Segmentation:
    """Result of `segment`.

    Attributes
    ----------
    objects : list of SegmentedObject, ordered by decreasing point count.
    level_from_camera : (4, 4) rigid transform, camera frame -> levelled frame.
    table_normal : (3,) unit normal of the table in the frame after R.
    timings_ms : milliseconds per stage.
    """

    objects: list[SegmentedObject]
    level_from_camera: np.ndarray
    table_normal: np.ndarray | None
    timings_ms: dict[str, float] = field(default_factory=dict)


def denoise(points: np.ndarray, neighbours: int, std_ratio: float, backend: str = "open3d"):
    """Boolean mask of the inliers of a statistical outlier filter (paper, Sec. III-A).

    A point is an outlier when the mean distance to its ``neighbours`` nearest neighbours is
    more than ``std_ratio`` standard deviations (sample standard deviation, as MATLAB's
    ``pcdenoise``) above the mean of that over all points. With fewer than 2 points nothing
    is removed.

    backend : "open3d" (``remove_statistical_outlier``, whose neighbour lists include the
        point itself: asking it for ``neighbours + 1`` scales every mean distance by the same
        factor, so the kept set is the same) or "scipy" (``cKDTree``).
    """
    n = len(points)
    if n < 2:
        return np.ones(n, dtype=bool)
    k = min(int(neighbours), n - 1)
    if backend == "open3d" and k == int(neighbours):
        import open3d as o3d

        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, np.float64)))
        _, ind = pc.remove_statistical_outlier(nb_neighbors=k + 1, std_ratio=float(std_ratio))
        keep = np.zeros(n, dtype=bool)
        keep[np.asarray(ind, dtype=np.int64)] = True
        return keep
    from scipy.spatial import cKDTree

    dist, _ = cKDTree(points).query(points, k=k + 1)
    mean = dist[:, 1:].mean(axis=1)
    return mean <= mean.mean() + std_ratio * mean.std(ddof=1)


def _label_cells(xz: np.ndarray, xz_all: np.ndarray, cell: float, max_cells: int):
    """Label 8-connected cells occupied by ``xz`` in a grid spanning ``xz_all`` (a superset).

    Returns per-point labels (1..L), the label grid, its origin cell, L, and the occupancy of
    ``xz_all`` (the points before denoising) in the same grid.
    """
    from scipy import ndimage

    ij_all = np.floor(xz_all / cell).astype(np.int64)
    origin = ij_all.min(axis=0)
    ij_all -= origin
    ij = np.floor(xz / cell).astype(np.int64) - origin
    shape = ij_all.max(axis=0) + 1
    if int(shape[0]) * int(shape[1]) > max_cells:
        raise ValueError(
            f"clustering grid of {shape[0]} x {shape[1]} cells exceeds max_grid_cells="
            f"{max_cells}; crop the work space with box_centre/box_size"
        )
    occ = np.zeros(tuple(shape), dtype=bool)
    occ[ij[:, 0], ij[:, 1]] = True
    grid, count = ndimage.label(occ, structure=np.ones((3, 3), dtype=int))
    occ_all = np.zeros(tuple(shape), dtype=bool)
    occ_all[ij_all[:, 0], ij_all[:, 1]] = True
    return grid[ij[:, 0], ij[:, 1]], grid, origin, count, occ_all


def _keep(points_per_label, cells_per_label, p: SegmentationParams) -> np.ndarray:
    if p.keep_rule == "authors":
        with np.errstate(divide="ignore"):
            ok = np.floor(np.log10(points_per_label)) > np.floor(np.log10(cells_per_label))
        return ok & (points_per_label >= 500)
    return points_per_label >= p.min_points


def _camera_points(depth_m, K, flat):
    """(N, 3) float32 camera-frame points of the flat pixel indices ``flat``.

    Gathers each pixel's row and column (faster than scaling whole images, even for most
    of a frame's pixels)."""
    h, w = depth_m.shape
    yr = ((np.arange(h) - K[1, 2]) / K[1, 1]).astype(np.float32)
    xr = ((np.arange(w) - K[0, 2]) / K[0, 0]).astype(np.float32)
    skew = np.float32(K[0, 1] / K[0, 0])
    rows, cols = np.divmod(np.asarray(flat, dtype=np.int64), w)
    z = depth_m.astype(np.float32, copy=False).ravel()[flat]
    out = np.empty((len(z), 3), dtype=np.float32)
    out[:, 2] = z
    out[:, 1] = z * yr[rows]
    out[:, 0] = z * (xr[cols] - skew * yr[rows])
    return out


def _to_level(cam: np.ndarray, level: np.ndarray) -> np.ndarray:
    """(N, 3) float64 levelled points of camera-frame points ``cam`` (N, 3)."""
    return cam.astype(np.float64) @ level[:3, :3].T + level[:3, 3]


def _random_subset(n: int, k: int, rng: np.random.Generator) -> np.ndarray:
    """A uniformly random subset of exactly ``k`` of ``range(n)``, in increasing order.

    The ``k`` indices with the smallest uniform keys (one partition, no sort).
    """
    if k >= n:
        return np.arange(n)
    if k <= 0:
        return np.zeros(0, dtype=np.int64)
    keys = rng.random(n)
    kth = np.partition(keys, k - 1)[k - 1]
    return np.flatnonzero(keys <= kth)[:k]


def _in_box(pts, p: SegmentationParams) -> np.ndarray:
    if p.box_centre is None:
        return np.ones(len(pts), dtype=bool)
    lo = np.asarray(p.box_centre) - 0.5 * np.asarray(p.box_size)
    hi = np.asarray(p.box_centre) + 0.5 * np.asarray(p.box_size)
    ok = (pts[:, 2] >= lo[2]) & (pts[:, 2] <= hi[2])
    for i in (0, 1):
        c = pts[:, i]
        ok &= (c >= lo[i]) & (c <= hi[i])
    return ok


def _empty(R, timings) -> Segmentation:
    T = np.eye(4)
    T[:3, :3] = R
    return Segmentation([], T, None, timings)


def segment(
    rgb,
    depth,
    K,
    params: SegmentationParams | None = None,
    *,
    camera_pose=None,
    depth_scale: float | None = None,
    seed: int | np.random.Generator = 0,
) -> Segmentation:
    """Run Algorithm 1 on one RGB-D frame.

    Parameters
    ----------
    rgb : (H, W, 3) uint8 or float 0-255, registered to the depth image.
    depth : (H, W) float32 metres (0/NaN invalid) or uint16 with ``depth_scale`` (default mm).
    K : (3, 3) intrinsics, pixels.
    params : SegmentationParams (paper defaults).
    camera_pose : optional (4, 4) world_from_camera (world z up); replaces the fixed R.
    depth_scale : metres per unit of integer depth (default 0.001).
    seed : int or Generator for the downsampling and MSAC.

    Returns
    -------
    Segmentation; its ``objects`` list is empty when nothing is found (no valid depth, an
    empty box, no table plane, no cluster large enough). Inconsistent inputs raise ValueError.
    """
    p = params or SegmentationParams()
    p.validate()
    rng = np.random.default_rng(seed)
    K = check_intrinsics(K)
    if isinstance(depth, _Metres):  # already checked by `recognize`
        depth_m = depth.array
    else:
        depth_m = depth_to_metres(depth, depth_scale)
    colours = check_rgb(rgb, depth_m.shape)
    R = default_levelling(p.tilt_deg) if camera_pose is None else levelling_from_pose(camera_pose)
    t = {}
    clock = time.perf_counter()

    def lap(name):
        nonlocal clock
        now = time.perf_counter()
        t[name] = (now - clock) * 1e3
        clock = now

    valid = np.flatnonzero(np.isfinite(depth_m.ravel()))  # line 2
    cam_all = _camera_points(depth_m, K, valid)
    inside_all = _in_box(cam_all, p)
    n_keep = int(round(p.alpha * len(valid)))  # line 3
    pick = _random_subset(len(valid), n_keep, rng)
    lap("cloud")
    pick = pick[inside_all[pick]]  # line 4
    flat, pts = valid[pick], cam_all[pick].astype(np.float64)
    E = pts @ R.T  # line 5
    lap("crop_rotate")
    if len(E) < 3:
        log.warning("segment: %d of %d valid points inside the work-space box; no objects",
                    len(E), len(valid))
        return _empty(R, t)
    plane = fit_plane(  # lines 6-7
        E,
        p.plane_threshold,
        p.plane_trials,
        rng,
        reference=np.array([0.0, 1.0, 0.0]),
        max_angle_deg=p.plane_max_angle_deg,
        score_points=p.plane_score_points,
        confidence=p.plane_confidence,
    )
    lap("plane")
    if plane is not None and plane.quality < p.plane_min_share:
        log.warning("segment: the best table plane holds only %.1f%% of the points",
                    100 * plane.quality)
        plane = None
    if plane is None:
        log.warning(
            "segment: no table plane with a normal within %s degrees of the expected one; "
            "no objects (give camera_pose, or set plane_max_angle_deg=None)",
            p.plane_max_angle_deg,
        )
        return _empty(R, t)
    R2 = rotation_between(plane.normal, [0.0, 1.0, 0.0])  # line 8
    F = E @ R2.T
    table_y = -plane.offset  # n . p + d = 0 -> height of the plane along n
    F[:, 1] -= table_y
    Rl = R2 @ R
    level = np.eye(4)
    level[:3, :3] = Rl
    level[1, 3] = -table_y
    keep, cut, peak = _table_cut(F[:, 1], p)  # line 9
    noise = _table_noise(F[:, 1], peak, p)
    min_height = peak + max(p.mask_min_height, p.mask_noise_sigmas * noise)
    lap("table")
    G, flat = F[keep], flat[keep]
    G_all, flat_all = G, flat
    for _ in range(p.denoise_passes):  # lines 10-11
        ok = denoise(G, p.denoise_neighbours, p.denoise_std_ratio, p.denoise_backend)
        G, flat = G[ok], flat[ok]
    lap("denoise")
    # only pixels above the table can join a mask: their height first, then x and z
    height = cam_all @ level[1, :3].astype(np.float32) + np.float32(level[1, 3])
    up = np.flatnonzero(inside_all & (height > min(cut, min_height)))
    lev_all = _to_level(cam_all[up], level)
    pix = _Pixels(valid[up], lev_all, depth_m.shape, cut, min_height, ~np.isfinite(depth_m),
                  depth_m, K, level)
    objects = _cluster(G, flat, G_all, flat_all, colours, pix, p)  # line 12
    lap("cluster")
    return Segmentation(objects, level, plane.normal, t)


def _table_cut(y: np.ndarray, p: SegmentationParams):
    """Keep points above the histogram peak (the table) plus ``table_offset``.

    Returns the mask and the cut height."""
    lo = float(y.min())
    nbins = int(np.ceil((float(y.max()) - lo) / p.bin_size)) + 1
    nbins = min(nbins, 1_000_000)
    counts = np.bincount(np.minimum(((y - lo) / p.bin_size).astype(np.int64), nbins - 1))
    search = counts if p.peak_search_bins is None else counts[: p.peak_search_bins]
    peak = lo + (int(np.argmax(search)) + 0.5) * p.bin_size
    cut = peak + p.table_offset
    return y > cut, cut, peak


def _table_noise(y: np.ndarray, peak: float, p: SegmentationParams, n: int = 20_000) -> float:
    """Robust standard deviation (1.4826 MAD) of the heights within ``table_offset`` of the
    table peak, metres, from an even subsample of at most ``n`` points (deterministic)."""
    step = max(1, len(y) // n)
    ys = y[::step]
    ys = ys[np.abs(ys - peak) < p.table_offset]
    if len(ys) < 10:
        return 0.0
    return float(1.4826 * np.median(np.abs(ys - np.median(ys))))


@dataclass
class _Metres:
    """A depth image already converted by `depth_to_metres` (skips a second conversion)."""

    array: np.ndarray


@dataclass
class _Pixels:
    """Valid pixels inside the box and above the table: flat indices, levelled points, the
    image shape, the table cut height, the mask-completion height and the (H, W) mask of
    pixels without valid depth."""

    flat: np.ndarray
    levelled: np.ndarray
    shape: tuple
    cut: float
    min_height: float
    invalid: np.ndarray
    depth: np.ndarray
    K: np.ndarray
    level: np.ndarray


def _cluster(G, flat, G_all, flat_all, colours, pix: _Pixels, p) -> list[SegmentedObject]:
    if len(G_all) == 0:
        return []
    labels, grid, origin, count, occ_all = _label_cells(
        G[:, [0, 2]] if len(G) else np.zeros((0, 2)), G_all[:, [0, 2]], p.cell_size,
        p.max_grid_cells,
    )
    npts = np.bincount(labels, minlength=count + 1)
    ncells = np.bincount(grid.ravel(), minlength=count + 1)
    kept = np.flatnonzero(_keep(npts, np.maximum(ncells, 1), p))
    kept = kept[kept > 0]
    if not p.mask_completion:
        groups = [[int(lab)] for lab in kept]
        foot = np.where(np.isin(grid, kept), grid, 0)
        cell_obj = np.zeros(count + 1, dtype=np.int64)
        cell_obj[kept] = np.arange(1, len(kept) + 1)
        obj_grid = cell_obj[foot]
        recovered = []
    else:
        lab_ij = np.floor(G[:, [0, 2]] / p.cell_size).astype(np.int64) - origin
        dens = np.zeros(grid.shape, dtype=np.int64)
        np.add.at(dens, (lab_ij[:, 0], lab_ij[:, 1]), 1)
        ij = np.floor(pix.levelled[:, [0, 2]] / p.cell_size).astype(np.int64) - origin
        ok = np.all((ij >= 0) & (ij < np.array(grid.shape)), axis=1)
        hi = ok & (pix.levelled[:, 1] > pix.cut)
        occ_all[ij[hi, 0], ij[hi, 1]] = True
        lo = ok & (pix.levelled[:, 1] > pix.min_height)
        hits = np.zeros(grid.shape, dtype=np.int64)
        np.add.at(hits, (ij[lo, 0], ij[lo, 1]), 1)
        groups, recovered, obj_grid = _components(
            grid, kept, occ_all, hits >= p.mask_cell_pixels, G_all, origin, dens, p
        )
    if not groups and not recovered:
        return []
    pix_label = _cell_labels(pix.levelled, obj_grid, origin, p.cell_size)
    pix_label[pix.levelled[:, 1] <= pix.min_height] = 0
    h, w = pix.shape
    lab_img = np.zeros(h * w, dtype=np.int64)
    lab_img[pix.flat] = pix_label
    own = _own_objects(groups, labels, count)
    lab_img[flat[own > 0]] = own[own > 0]  # a cluster's own pixels are always in its mask
    lab_img = lab_img.reshape(h, w)
    if p.mask_completion and p.mask_fill_invalid:
        _fill_invalid(lab_img, pix.invalid, colours, p)
    if p.mask_completion and p.mask_join_pairs > 0 and len(groups) + len(recovered) > 1:
        obj_grid = _join_surfaces(lab_img, obj_grid, groups, recovered, pix, p)
        own = _own_objects(groups, labels, count)
    if p.mask_completion and p.mask_rims and len(groups) + len(recovered) > 1:
        parts = [G[own == i + 1][:, [0, 2]] for i in range(len(groups))]
        if recovered:
            rec_label = _cell_labels(G_all, obj_grid, origin, p.cell_size)
            parts += [G_all[rec_label == len(groups) + j + 1][:, [0, 2]]
                      for j in range(len(recovered))]
        obj_grid = _merge_rims(parts, lab_img, obj_grid, groups, recovered, origin, pix, p)
        own = _own_objects(groups, labels, count)
    if p.mask_completion:
        _fill_floors(lab_img, obj_grid, origin, pix, p)
    if p.mask_completion and p.mask_refine_px > 0:
        _refine_edges(lab_img, colours, p)
    if p.object_points == "footprint":
        all_label = _cell_labels(G_all, obj_grid, origin, p.cell_size)
    rec_label = _cell_labels(G_all, obj_grid, origin, p.cell_size) if recovered else None
    rgb_flat = colours.reshape(-1, 3)
    out = []
    for i in range(len(groups) + len(recovered)):
        k = i + 1
        if (groups[i] if i < len(groups) else recovered[i - len(groups)]) is None:
            continue  # merged into another object
        if i >= len(groups) or p.object_points == "footprint":
            sel_all = (rec_label if i >= len(groups) else all_label) == k
            pts, fl = G_all[sel_all], flat_all[sel_all]
        else:
            sel = own == k
            pts, fl = G[sel], flat[sel]
        out.append(SegmentedObject(pts, rgb_flat[fl].astype(np.float32), fl, lab_img == k,
                                   recovered=i >= len(groups)))
    order = np.argsort([-len(o.points) for o in out], kind="stable")
    return [out[i] for i in order]


def _own_objects(groups, labels, count) -> np.ndarray:
    """(N,) object number (1..; 0: none) of each denoised point, from its cluster label."""
    point_obj = np.zeros(count + 1, dtype=np.int64)
    for i, g in enumerate(groups):
        if g:
            point_obj[g] = i + 1
    return point_obj[labels]


def _merge_rims(parts, lab_img, obj_grid, groups, recovered, origin, pix, p):
    """Merge the objects that are arcs of one rim (`recognition.rims`), in place.

    Two objects merge when their points lie on one circle (`rims.same_rim`) and their masks
    touch in the image (within ``mask_rim_gap_px`` at 640 px width): the outer wall in
    front of a rim and the inner wall beyond it meet at the rim. The merged object takes the
    cells inside its rim and the pixels above the noise height over them. A merged group
    becomes None in ``groups`` (its clusters join the first's), a merged recovered object
    None in ``recovered``.

    Parameters
    ----------
    parts : list of (N_i, 2) XOZ points, metres, of each object (groups, then recovered).
    lab_img : (H, W) int object numbers (1..), modified in place.
    obj_grid : (I, J) int object number of each XOZ cell.

    Returns
    -------
    obj_grid : the updated grid.
    """
    from scipy import ndimage

    gap = max(1, int(round(p.mask_rim_gap_px * lab_img.shape[1] / 640.0)))
    slices = ndimage.find_objects(lab_img)
    near: dict[int, np.ndarray] = {}  # object index -> the object numbers its mask touches

    def touching(i):
        if i not in near:
            sl = slices[i] if i < len(slices) else None
            if sl is None:
                near[i] = np.zeros(0, dtype=np.int64)
            else:
                box = tuple(slice(max(s.start - gap, 0), s.stop + gap) for s in sl)
                grown = ndimage.binary_dilation(lab_img[box] == i + 1, iterations=gap)
                near[i] = np.unique(lab_img[box][grown])
        return near[i]

    def touch(a, b):  # masks are merged only later: the parts' own masks decide
        return any(np.isin(np.asarray(b) + 1, touching(i)).any() for i in a)

    found = rim_groups(parts, touch=touch, max_radius=p.mask_rim_max_radius,
                       band=p.mask_rim_band, share=p.mask_rim_share, cover=p.mask_rim_cover)
    for members, circle in found:
        if circle is None:
            continue
        first = min(members)
        for m in members:
            if m != first:
                obj_grid = _merge_into(first, m, lab_img, obj_grid, groups, recovered)
        i, j = np.indices(obj_grid.shape)
        cx = (i + origin[0] + 0.5) * p.cell_size - circle.centre[0]
        cz = (j + origin[1] + 0.5) * p.cell_size - circle.centre[1]
        inside = (cx**2 + cz**2 <= circle.radius**2) & (obj_grid == 0)
        obj_grid = np.where(inside, first + 1, obj_grid)
        cells = _cell_labels(pix.levelled, inside.astype(np.int64), origin, p.cell_size) > 0
        add = pix.flat[cells & (pix.levelled[:, 1] > pix.min_height)]
        lab_img.ravel()[add[lab_img.ravel()[add] == 0]] = first + 1
    return obj_grid


def _merge_into(first, m, lab_img, obj_grid, groups, recovered):
    """Merge object ``m`` into object ``first`` (indices, ``first < m``): its mask (in place),
    its cells and its clusters; it becomes None in ``groups`` or ``recovered``. Returns the
    updated ``obj_grid``."""
    ng = len(groups)
    if m < ng:  # then first < ng too
        groups[first].extend(groups[m])
        groups[m] = None
    else:
        recovered[m - ng] = None
    lab_img[lab_img == m + 1] = first + 1
    return np.where(obj_grid == m + 1, first + 1, obj_grid)


def _join_surfaces(lab_img, obj_grid, groups, recovered, pix, p):
    """Merge objects whose masks meet along a continuous surface, in place.

    The denoise strips the sparse points of a face seen at a grazing angle (the side of a
    box), and what remains of it can be a cluster of its own, a cell or two from the rest.
    Where two masks meet in the image, a pixel pair across the border belongs to one surface
    when their points are within ``mask_join_dist`` in 3-D; two objects apart meet in the
    image only where one hides the other, with a jump in depth of at least their distance.
    Objects with at least ``mask_join_pairs`` such pairs are merged (measured on the rendered
    scenes: 13-117 pairs between the parts of one box, none between two objects). Returns
    the updated ``obj_grid``.
    """
    w = lab_img.shape[1]
    flat = lab_img.ravel()
    on = (lab_img > 0) & ~pix.invalid
    a_all, b_all = [], []
    for off, (sa, sb) in ((1, (np.s_[:, :-1], np.s_[:, 1:])), (w, (np.s_[:-1], np.s_[1:]))):
        meet = on[sa] & on[sb] & (lab_img[sa] != lab_img[sb])  # neighbours in two masks
        r, c = np.nonzero(meet)
        a = r * w + c
        a_all.append(a)
        b_all.append(a + off)
    a, b = np.concatenate(a_all), np.concatenate(b_all)
    if not len(a):
        return obj_grid
    d = np.linalg.norm(_camera_points(pix.depth, pix.K, a) - _camera_points(pix.depth, pix.K, b),
                       axis=1)
    close = d < p.mask_join_dist
    la, lb = flat[a[close]], flat[b[close]]
    pairs, counts = np.unique(np.c_[np.minimum(la, lb), np.maximum(la, lb)], axis=0,
                              return_counts=True)
    root = np.arange(len(groups) + len(recovered) + 1)  # object number -> merged into
    for x, y in pairs[counts >= p.mask_join_pairs]:  # one iteration per merge
        first, m = sorted((_root(root, x), _root(root, y)))
        if first != m:
            obj_grid = _merge_into(first - 1, m - 1, lab_img, obj_grid, groups, recovered)
            root[m] = first
    return obj_grid


def _root(root: np.ndarray, k: int) -> int:
    while root[k] != k:
        k = root[k]
    return int(k)


def _refine_edges(lab_img: np.ndarray, rgb: np.ndarray, p) -> None:
    """Move each mask's silhouette to the colour edge, in place.

    The depth edge of a structured-light sensor lies a few pixels off the colour edge: its
    correlation window and lateral noise spread a foreground object's depth over the
    background next to it, and its shadow takes depth from the object's own rim. Within
    ``mask_refine_px`` (at 640 px width) of its silhouette, a pixel belongs to the mask when
    its colour is nearer the mean colour of the mask's core nearby (pixels farther inside
    than that) than the mean colour of what lies outside nearby (pixels of no object
    farther outside), by at least ``mask_refine_margin`` (RGB units, 0-255); otherwise it
    keeps its label. Other objects' pixels are never taken.
    """
    from scipy import ndimage

    h, w = lab_img.shape
    r = int(round(p.mask_refine_px * w / 640.0))
    if r <= 0:
        return
    win = 4 * r + 1
    for k, sl in enumerate(ndimage.find_objects(lab_img), start=1):  # one per object
        if sl is None:
            continue
        box = tuple(slice(max(a.start - 3 * r, 0), min(a.stop + 3 * r, n))
                    for a, n in zip(sl, (h, w), strict=True))
        lab = lab_img[box]
        mask = lab == k
        core = ndimage.binary_erosion(mask, iterations=r)
        grown = ndimage.binary_dilation(mask, iterations=r)
        out = ~grown & (lab == 0)
        band = grown & ~core & ((lab == 0) | mask)
        if not core.any() or not out.any() or not band.any():
            continue
        d_in, d_out = _local_distances(rgb[box][..., :3].astype(np.float32), (core, out), win)
        take = band & (d_in + p.mask_refine_margin < d_out)
        drop = band & mask & (d_out + p.mask_refine_margin < d_in)
        lab[take & (lab == 0)] = k
        lab[drop] = 0


def _local_distances(col: np.ndarray, sels, win: int) -> list[np.ndarray]:
    """For each (H, W) bool selection of ``sels``: the RGB distance of each pixel of ``col``
    (H, W, 3) from the mean colour of the selected pixels in the ``win``-square window
    around it (inf where the window holds none). One filter pass for all selections."""
    from scipy import ndimage

    stack = np.concatenate([np.concatenate([m[..., None], col * m[..., None]], axis=-1)
                            for m in sels], axis=-1).astype(np.float32)
    sums = ndimage.uniform_filter(stack, size=(win, win, 1), mode="constant")
    out = []
    for i in range(len(sels)):
        n, total = sums[..., 4 * i], sums[..., 4 * i + 1: 4 * i + 4]
        with np.errstate(invalid="ignore", divide="ignore"):
            d = np.sqrt(((col - total / n[..., None]) ** 2).sum(axis=-1))
        out.append(np.where(n > 1e-6, d, np.inf))
    return out


def _fill_floors(lab_img, obj_grid, origin, pix, p) -> None:
    """Give each mask the valid pixels it encloses in the image whose points lie over its
    own footprint (its cells' convex hull), at any height (in place): the floor of a bowl,
    seen inside its rim at the table's height; and, with ``mask_fill_invalid``, the pixels
    without depth it encloses."""
    from scipy import ndimage

    for k, sl in enumerate(ndimage.find_objects(lab_img), start=1):
        if sl is None:
            continue
        sub = lab_img[sl]
        shut = ndimage.binary_closing(np.pad(sub == k, 3), iterations=3)[3:-3, 3:-3]
        hole = ndimage.binary_fill_holes(shut) & (sub == 0)
        if p.mask_fill_invalid:
            sub[hole & pix.invalid[sl]] = k
        hole &= ~pix.invalid[sl]
        if not hole.any():
            continue
        r, c = np.nonzero(hole)
        flat = (r + sl[0].start) * lab_img.shape[1] + (c + sl[1].start)
        lev = _to_level(_camera_points(pix.depth, pix.K, flat), pix.level)
        on = _in_hull(lev[:, [0, 2]], np.argwhere(obj_grid == k), origin, p.cell_size)
        sub[r[on], c[on]] = k


def _in_hull(xz: np.ndarray, cells: np.ndarray, origin, cell: float) -> np.ndarray:
    """(N,) bool: which points of ``xz`` (N, 2) lie in the convex hull of the grid cells
    ``cells`` (M, 2) (their corners, so that one cell is a square)."""
    from scipy.spatial import Delaunay, QhullError

    if not len(cells):
        return np.zeros(len(xz), dtype=bool)
    corners = (cells[:, None, :] + origin + np.array([[0, 0], [0, 1], [1, 0], [1, 1]]))
    corners = np.unique(corners.reshape(-1, 2), axis=0) * cell
    try:
        return Delaunay(corners).find_simplex(xz) >= 0
    except QhullError:  # collinear cells: a degenerate hull holds nothing
        return np.zeros(len(xz), dtype=bool)


def _components(grid, kept, occupied, low, G_all, origin, dens, p):
    """Objects of mask completion and their footprints in the XOZ grid.

    Parameters
    ----------
    grid : (I, J) int, the paper's cluster labels (0: empty).
    kept : (K,) int, the labels kept as objects.
    occupied : (I, J) bool, cells of the points before denoising and of every
        full-resolution pixel above the table cut.
    low : (I, J) bool, cells holding at least ``mask_cell_pixels`` full-resolution pixels
        above the noise height (``mask_min_height`` / ``mask_noise_sigmas``).
    G_all : (N, 3) the downsampled points above the table cut, before denoising.
    dens : (I, J) int, denoised points per cell.

    Returns
    -------
    groups : list of lists of cluster labels, one list per object.
    recovered : list of region numbers of ``comp`` that are objects the denoise removed.
    obj_grid : (I, J) int, object number (1.. for groups, then recovered) of each cell.

    Rules (module notes): a region of ``occupied`` holding one kept cluster is its
    footprint; a region holding several is shared by growing each by up to
    ``mask_dilation_cells``; a region holding no cluster at all but passing the keep rule
    with its points before denoising is a recovered object. Then each region of ``low``
    holding one object is given to it; a region of ``low`` holding several objects merges
    them when it has at least ``mask_merge_cells`` cells more than one cell away from all of
    their footprints (a body that joins them below the table cut: the front and back arcs
    of a bowl's rim), else it is left as it is. Last, each footprint's holes are filled.
    """
    from scipy import ndimage

    eight = np.ones((3, 3), dtype=int)
    comp, n = ndimage.label(occupied | (grid > 0), structure=eight)
    kgrid = np.where(np.isin(grid, kept), grid, 0)
    foot = _share(kgrid, comp, n, occupied, p.mask_dilation_cells)
    # cluster label -> object number
    obj_of_label = np.zeros(int(grid.max()) + 1, dtype=np.int64)
    obj_of_label[kept] = np.arange(1, len(kept) + 1)
    obj_grid = obj_of_label[foot]
    groups = [[int(lab)] for lab in kept]
    recovered = []
    if p.mask_recover:
        has_kept = np.zeros(n + 1, dtype=bool)
        has_kept[comp[kgrid > 0]] = True
        ij = np.floor(G_all[:, [0, 2]] / p.cell_size).astype(np.int64) - origin
        npts = np.bincount(comp[ij[:, 0], ij[:, 1]], minlength=n + 1)
        ncells = np.bincount(comp.ravel(), minlength=n + 1)
        # denoised points per region: the denoise must have removed most of it
        on = grid > 0
        nden = np.bincount(comp[on], weights=dens[on], minlength=n + 1)
        ok = _keep(npts, np.maximum(ncells, 1), p) & ~has_kept & (nden < 0.5 * npts)
        ok[0] = False
        recovered = [int(c) for c in np.flatnonzero(ok)]
        rec_of_comp = np.zeros(n + 1, dtype=np.int64)
        rec_of_comp[recovered] = np.arange(len(kept) + 1, len(kept) + len(recovered) + 1)
        obj_grid = np.where(obj_grid > 0, obj_grid, rec_of_comp[comp])
    obj_grid = _extend_low(obj_grid, low, groups, p)
    for k, sl in enumerate(ndimage.find_objects(obj_grid), start=1):
        if sl is None:
            continue
        sub = obj_grid[sl]
        filled = ndimage.binary_fill_holes(sub == k) & (sub == 0)
        sub[filled] = k
    # renumber after merges: drop emptied groups (their cells now carry another number)
    present = np.zeros(len(groups) + len(recovered) + 1, dtype=bool)
    present[np.unique(obj_grid)] = True
    keep_g = [i for i in range(len(groups)) if present[i + 1] and groups[i]]
    keep_r = [j for j in range(len(recovered)) if present[len(groups) + j + 1]]
    renum = np.zeros(len(present), dtype=np.int64)
    renum[[i + 1 for i in keep_g]] = np.arange(1, len(keep_g) + 1)
    renum[[len(groups) + j + 1 for j in keep_r]] = np.arange(
        len(keep_g) + 1, len(keep_g) + len(keep_r) + 1
    )
    return [groups[i] for i in keep_g], [recovered[j] for j in keep_r], renum[obj_grid]


def _share(kgrid, comp, n, occupied, cells):
    """A region holding exactly one kept cluster belongs to it entirely; regions holding
    several are shared by growing each cluster by up to ``cells`` steps (8-connected)."""
    from scipy import ndimage

    out = kgrid
    for _ in range(cells):
        grown = ndimage.grey_dilation(out, size=(3, 3))
        out = np.where((out == 0) & occupied, grown, out)
    on = kgrid > 0
    pairs = np.unique(np.stack([comp[on], kgrid[on]], axis=1), axis=0)
    per_comp = np.bincount(pairs[:, 0], minlength=n + 1)
    single = pairs[per_comp[pairs[:, 0]] == 1]
    owner = np.zeros(n + 1, dtype=kgrid.dtype)
    owner[single[:, 0]] = single[:, 1]
    fill = (kgrid == 0) & (owner[comp] > 0)
    out = out.copy()
    out[fill] = owner[comp][fill]
    return out


def _extend_low(obj_grid, low, groups, p):
    """Give regions of ``low`` cells to the object they hold, merging where one region's
    cells away from every footprint join several objects (see `_components`); ``groups``
    is updated in place (a merged group empties into the first)."""
    from scipy import ndimage

    eight = np.ones((3, 3), dtype=int)
    low_comp, n_low = ndimage.label(low | (obj_grid > 0), structure=eight)
    on = obj_grid > 0
    pairs = np.unique(np.stack([low_comp[on], obj_grid[on]], axis=1), axis=0)
    per_low = np.bincount(pairs[:, 0], minlength=n_low + 1)
    owner = np.zeros(n_low + 1, dtype=np.int64)
    single = pairs[per_low[pairs[:, 0]] == 1]
    owner[single[:, 0]] = single[:, 1]
    multi = np.flatnonzero(per_low > 1)
    if len(multi):
        near = ndimage.binary_dilation(on, structure=eight)
        away = np.bincount(low_comp[low & ~near], minlength=n_low + 1)
        ng = len(groups)
        for c in multi[away[multi] >= p.mask_merge_cells]:  # one iteration per region
            objs = pairs[pairs[:, 0] == c, 1]
            if np.any(objs > ng):  # a recovered object is never merged
                continue
            first = int(objs.min())
            for o in objs[objs != first]:
                groups[first - 1].extend(groups[o - 1])
                groups[o - 1] = []
                obj_grid = np.where(obj_grid == o, first, obj_grid)
            owner[c] = first
    grow = (obj_grid == 0) & (owner[low_comp] > 0)
    obj_grid = obj_grid.copy()
    obj_grid[grow] = owner[low_comp][grow]
    return obj_grid


def _fill_invalid(lab_img: np.ndarray, invalid: np.ndarray, rgb: np.ndarray, p) -> None:
    """Give the masks pixels without valid depth (in place).

    Registration and sensor dropouts leave pixels without depth inside and along a
    silhouette (a band at depth edges, faces seen at grazing angles); they cannot be placed
    in the XOZ grid. First each mask takes the invalid pixels it encloses; then masks grow
    into invalid pixels, one 4-neighbour step at a time for up to ``mask_fill_px`` steps
    (scaled by width / 640), where a pixel's colour lies within ``mask_colour_tol`` (RGB
    distance, 0-255) of the colour of the mask pixel the growth started from (so that it
    cannot drift along a gradient). The valid pixels of no mask (the table, the rest)
    grow at the same time by the same rule, and an invalid pixel goes to whichever
    neighbour's starting colour is nearest: the depth shadow on the table stays table.
    """
    from scipy import ndimage

    for k, sl in enumerate(ndimage.find_objects(lab_img), start=1):
        if sl is None:
            continue
        sub = lab_img[sl]
        filled = ndimage.binary_fill_holes(sub == k) & (sub == 0) & invalid[sl]
        sub[filled] = k
    h, w = lab_img.shape
    steps = int(round(p.mask_fill_px * w / 640.0))
    if steps <= 0 or p.mask_colour_tol <= 0 or not lab_img.any():
        return
    rows, cols = np.flatnonzero(lab_img.any(1)), np.flatnonzero(lab_img.any(0))
    r0, r1 = max(rows[0] - steps, 0), min(rows[-1] + steps + 1, h)
    c0, c1 = max(cols[0] - steps, 0), min(cols[-1] + steps + 1, w)
    out = lab_img[r0:r1, c0:c1]  # a view: writes go to lab_img
    inv = invalid[r0:r1, c0:c1]
    pad = 4  # neighbours and the two pixels behind them stay inside the padded crop
    lab = np.pad(np.where(~inv & (out == 0), -1, out), pad).ravel()  # -1: no mask, valid
    col = np.pad(rgb[r0:r1, c0:c1, :3].astype(np.float32), ((pad, pad), (pad, pad), (0, 0)))
    wp = out.shape[1] + 2 * pad
    col = col.reshape(-1, 3)
    near = ndimage.maximum_filter(out > 0, size=2 * steps + 1)
    cand = np.flatnonzero((np.pad(inv & near & (out == 0), pad)).ravel())
    grown_ref = np.zeros_like(col)  # the colour a growth from each pixel compares with
    _seed_colours(lab, col, cand, wp, grown_ref)
    tol2 = np.float32(p.mask_colour_tol) ** 2
    offsets = (1, -1, wp, -wp)
    pending = np.zeros(lab.size, dtype=bool)
    pending[cand] = True
    # a candidate can only change when a neighbour has just been labelled: each step looks
    # at the candidates beside the pixels the last step labelled (the first: beside any)
    front = cand[np.logical_or.reduce([lab[cand + off] != 0 for off in offsets])]
    for _ in range(steps):  # one iteration per pixel step, vectorised over the front
        if not len(front):
            break
        best = np.full(len(front), np.inf, dtype=np.float32)
        best_lab = np.zeros(len(front), dtype=lab.dtype)
        best_ref = np.zeros((len(front), 3), dtype=np.float32)
        for off in offsets:
            nb = front + off
            nl = lab[nb]
            ref = grown_ref[nb]
            d = ((col[front] - ref) ** 2).sum(1)
            better = (nl != 0) & (d < best)
            best[better], best_lab[better], best_ref[better] = d[better], nl[better], ref[better]
        add = (best_lab != 0) & (best <= tol2)
        if not add.any():
            break
        added = front[add]
        lab[added] = best_lab[add]
        grown_ref[added] = best_ref[add]
        pending[added] = False
        nb = np.unique(np.concatenate([added + off for off in offsets]))
        front = nb[pending[nb]]
    lab = lab.reshape(-1, wp)[pad:-pad, pad:-pad]
    take = (out == 0) & (lab > 0)
    out[take] = lab[take]


def _seed_colours(lab, col, cand, wp, out, erode: int = 1, half: int = 3) -> None:
    """Write into ``out`` (N, 3), at each labelled pixel 4-adjacent to a candidate of
    ``cand``, the mean colour of the pixels of its label at least ``erode`` pixels inside
    that label within a (2 half + 1)-square window (its own colour where there are none):
    silhouette pixels mix the colours of both sides (optics, demosaicing), so growth
    compares with the colour just inside. ``lab`` and ``col`` are a flattened crop of row
    length ``wp`` padded by at least ``half`` pixels."""
    from scipy import ndimage

    img = lab.reshape(-1, wp)
    size = 2 * erode + 1
    inner = ndimage.minimum_filter(img, size) == ndimage.maximum_filter(img, size)
    inner = (inner & (img != 0)).ravel()
    seeds = np.unique(np.concatenate([cand + off for off in (1, -1, wp, -wp)]))
    seeds = seeds[lab[seeds] != 0]
    total = np.zeros((len(seeds), 3), dtype=np.float32)
    count = np.zeros(len(seeds), dtype=np.float32)
    for dr in range(-half, half + 1):  # one iteration per window offset, vectorised
        for dc in range(-half, half + 1):
            idx = seeds + dr * wp + dc
            m = inner[idx] & (lab[idx] == lab[seeds])
            total += col[idx] * m[:, None]
            count += m
    ok = count > 0
    ref = col[seeds].copy()
    ref[ok] = total[ok] / count[ok, None]
    out[seeds] = ref


def _cell_labels(points, grid, origin, cell) -> np.ndarray:
    """Label of the grid cell under each levelled point (0 outside the grid)."""
    ij = np.floor(points[:, [0, 2]] / cell).astype(np.int64) - origin
    ok = np.all((ij >= 0) & (ij < np.array(grid.shape)), axis=1)
    out = np.zeros(len(points), dtype=np.int64)
    out[ok] = grid[ij[ok, 0], ij[ok, 1]]
    return out
