"""Camera views of a scene, generated deterministically from its geometry and a seed, or
given explicitly; stored as JSON next to the scene's PLY:
{"views": [{"name", "position": [x, y, z], "look_at": [x, y, z], "up": [x, y, z], "fov_y_deg"}]}

A generated camera stands inside the scene, in its open space, at about eye height above
the geometry below it, and looks across the scene at geometry far away: the views are
what a person walking through the scene would see, never a look at it from outside.
Open space is found on a voxel grid: voxels hit by triangles (grown by one voxel so that
thin walls leak no space) are solid; the largest connected region of the others is the
open space (the room, the street, the air above the forest floor); closed cavities such
as the inside of a building or a box are not.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
from scipy import ndimage

from harness.atomic_files import atomic_write
from harness.scenes import SceneInputError
from harness.scenes.geometry import bounds

VIEWS_VERSION = 1  # bump when generated views change, so cached view files are remade
DEFAULT_FOV_Y_DEG = 60.0
UP = (0.0, 1.0, 0.0)
GRID_CELLS = 128  # along the longest side of the bounds
EYE_HEIGHT = 1.7  # metres, or a quarter of the scene's height when that is less
DIRECTIONS_TRIED = 96
DECIMALS = 5  # of the coordinates written
VIEW_KEYS = ("name", "position", "look_at", "up", "fov_y_deg")
PARALLEL_SINE = 1e-6  # up this close to the view direction counts as along it (as the core counts)
_VIEW_NAME = re.compile(r"[A-Za-z0-9_-]+")  # as the core accepts


def generate_views(vertices: np.ndarray, faces: np.ndarray, count: int, seed: int,
                   fov_y_deg: float = DEFAULT_FOV_Y_DEG) -> list[dict]:
    """count views placed in the scene; a SceneInputError where no valid view can be placed
    (a scene without surface, or too small for the coordinates' decimals)."""
    if count < 1:
        raise SceneInputError(f"cannot place {count} views: the count must be at least 1")
    _check_fov(fov_y_deg)
    _check_surface(vertices, faces)
    rng = np.random.Generator(np.random.PCG64(seed))
    grid = _VoxelGrid(vertices, faces, rng)
    candidates = grid.eye_height_candidates()
    if len(candidates) == 0:
        raise SceneInputError("cannot place views: the scene has no open space to stand in")
    views = []
    for index, voxel in enumerate(grid.spread(candidates, count, rng)):
        position = grid.center(voxel) + rng.uniform(-0.25, 0.25, 3) * grid.voxel
        view = {"name": f"view{index}", "position": _rounded(position),
                "look_at": _rounded(grid.far_target(position, rng)), "up": list(UP), "fov_y_deg": fov_y_deg}
        problem = view_problem(view)  # the target may round onto the camera in a tiny scene
        if problem:
            extent = " x ".join(f"{side:.3g}" for side in grid.high - grid.low)
            raise SceneInputError(f"cannot place a valid view {index}: {problem} (the scene spans {extent}; "
                                  f"coordinates have {DECIMALS} decimals)")
        views.append(view)
    return views


def write_views(path: Path, views: list[dict]) -> None:
    """Writes the views after checking each (see view_problem)."""
    _check_views(Path(path), views)
    atomic_write(Path(path), (json.dumps({"views": views}, indent=1) + "\n").encode())


def read_views(path: Path) -> list[dict]:
    """The views of a views JSON, each checked (see view_problem)."""
    path = Path(path)
    try:
        document = json.loads(path.read_bytes())
    except OSError as error:
        raise SceneInputError(f"{path}: cannot read: {error.strerror or error}") from None
    except json.JSONDecodeError as error:
        raise SceneInputError(f"{path}: not JSON: {error.msg} (line {error.lineno}, column {error.colno})") from None
    except (ValueError, RecursionError) as error:  # not UTF-8 text, or nested too deep
        raise SceneInputError(f"{path}: not a JSON text the harness can read: {error}") from None
    if not isinstance(document, dict) or set(document) != {"views"} or not isinstance(document["views"], list):
        raise SceneInputError(f'{path}: expected {{"views": [...]}}')
    _check_views(path, document["views"])
    return document["views"]


def view_problem(view) -> str | None:
    """What makes a view one the core refuses, in words (None: nothing), checked as the core
    checks it: the keys are VIEW_KEYS, the name is made of A-Z a-z 0-9 _ -, the points are
    three finite float32 numbers, look_at is away from position, up is non-zero and not
    along the view direction, the field of view is within (0, 180) degrees."""
    if not isinstance(view, dict):
        return "not an object"
    if set(view) != set(VIEW_KEYS):
        return f"has the keys {sorted(map(str, view))}, not {list(VIEW_KEYS)}"
    if not isinstance(view["name"], str) or not _VIEW_NAME.fullmatch(view["name"]):
        return f"the name {view['name']!r} is not a non-empty string of A-Z a-z 0-9 _ -"
    points = {}
    for key in ("position", "look_at", "up"):
        points[key] = _point(view[key])
        if points[key] is None:
            return f"{key} is not three finite numbers (float32)"
    if not _is_number(view["fov_y_deg"]) or not 0 < view["fov_y_deg"] < 180:
        return "fov_y_deg is not a number between 0 and 180"
    direction, up = points["look_at"] - points["position"], points["up"]
    if not direction.any():
        return "look_at is the position"
    if not up.any():
        return "up is zero"
    # In units of the largest component, so that tiny or huge vectors do not under- or overflow.
    direction, up = direction / np.abs(direction).max(), up / np.abs(up).max()
    if np.linalg.norm(np.cross(direction, up)) <= PARALLEL_SINE * np.linalg.norm(direction) * np.linalg.norm(up):
        return "up is along the view direction"
    return None


def _check_views(path: Path, views: list) -> None:
    if not views:
        raise SceneInputError(f"{path}: no views")
    names = set()
    for index, view in enumerate(views):
        problem = view_problem(view)
        if problem:
            raise SceneInputError(f"{path}: view {index}: {problem}")
        if view["name"] in names:
            raise SceneInputError(f"{path}: view {index}: the name {view['name']!r} is taken by an earlier view")
        names.add(view["name"])


def _is_number(value) -> bool:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:  # an int beyond float range
        return False


def _point(value) -> np.ndarray | None:
    """The point in float32 as the core reads it (as float64, for exact differences)."""
    if not isinstance(value, (list, tuple)) or len(value) != 3 or not all(_is_number(c) for c in value):
        return None
    point = np.array(value, dtype=np.float64)
    if not (np.abs(point) <= np.finfo(np.float32).max).all():
        return None
    return point.astype(np.float32).astype(np.float64)


def _check_fov(fov_y_deg: float) -> None:
    if not _is_number(fov_y_deg) or not 0 < fov_y_deg < 180:
        raise SceneInputError(f"cannot place views with a field of view of {fov_y_deg} degrees (0 to 180)")


def _check_surface(vertices: np.ndarray, faces: np.ndarray) -> None:
    """Views need something to look at: a surface with an extent."""
    if len(faces) == 0:
        raise SceneInputError("cannot place views: the scene has no triangles")
    low, high = bounds(vertices, faces)
    if not (high > low).any():
        raise SceneInputError("cannot place views: all vertices of the scene are at one point")
    chunk = 1 << 20  # mostly the first chunk has a triangle with area: bounded memory, early exit
    for start in range(0, len(faces), chunk):
        corners = np.asarray(vertices, dtype=np.float64)[faces[start : start + chunk]]
        if np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]).any():
            return
    raise SceneInputError("cannot place views: every triangle of the scene has zero area (no surface to see)")


def _rounded(point: np.ndarray) -> list[float]:
    return [round(float(c), DECIMALS) for c in point]


class _VoxelGrid:
    def __init__(self, vertices: np.ndarray, faces: np.ndarray, rng: np.random.Generator):
        low, high = bounds(vertices, faces)
        self.low, self.high = low.astype(np.float64), high.astype(np.float64)
        extent = np.maximum(self.high - self.low, 1e-9)
        self.voxel = extent.max() / GRID_CELLS
        self.shape = np.maximum(np.ceil(extent / self.voxel).astype(int), 1)
        solid = np.zeros(self.shape, dtype=bool)
        for points in _surface_samples(vertices, faces, self.voxel, rng):
            solid[tuple(self.index(points).T)] = True
        self.solid = solid
        grown = ndimage.binary_dilation(solid, iterations=1)
        labels, regions = ndimage.label(~grown)
        if regions == 0:  # geometry everywhere: stand anywhere not solid
            self.open = ~solid
        else:
            sizes = np.bincount(labels.ravel())[1:]
            self.open = labels == 1 + int(np.argmax(sizes))
        height = self.high[1] - self.low[1]
        self.eye_cells = max(1, int(round(min(EYE_HEIGHT, height / 4) / self.voxel)))

    def index(self, points: np.ndarray) -> np.ndarray:
        cells = np.floor((points - self.low) / self.voxel).astype(int)
        return np.clip(cells, 0, self.shape - 1)

    def center(self, voxel: np.ndarray) -> np.ndarray:
        return np.minimum(self.low + (np.asarray(voxel) + 0.5) * self.voxel, self.high)

    def eye_height_candidates(self) -> np.ndarray:
        """Open voxels with solid ground about eye height below them; all open voxels when
        there are none (a scene without a floor)."""
        open_voxels = np.argwhere(self.open)
        if len(open_voxels) == 0:
            open_voxels = np.argwhere(~self.solid)
        # Height above the highest solid voxel below each voxel of the column.
        y = np.arange(self.shape[1])
        solid_height = np.where(self.solid, y[None, :, None], -1)
        ground_below = np.maximum.accumulate(solid_height, axis=1)
        x, yy, z = open_voxels.T
        ground = ground_below[x, yy, z]
        above = yy - ground
        near_eye = (ground >= 0) & (above >= self.eye_cells) & (above <= 2 * self.eye_cells + 1)
        if not near_eye.any():
            return open_voxels
        # Stand on the lower levels (the street, not the roofs): ground within a few metres
        # (or a quarter of the scene's height) of the lowest ground found.
        lowest = ground[near_eye].min()
        low_level = ground <= lowest + max(3.0, (self.high[1] - self.low[1]) / 4) / self.voxel
        candidates = open_voxels[near_eye & low_level]
        # Away from the sides of the scene and from nearby geometry, so that a camera does
        # not face a wall at arm's length or look out of the scene from its edge.
        margin = 0.1 * (self.shape[[0, 2]] - 1)
        horizontal = candidates[:, [0, 2]]
        inner = np.all((horizontal >= margin) & (horizontal <= self.shape[[0, 2]] - 1 - margin), axis=1)
        clearance = ndimage.distance_transform_edt(~self.solid)[tuple(candidates.T)]
        roomy = inner & (clearance >= 0.5 * self.eye_cells + 1)
        return candidates[roomy] if roomy.any() else candidates

    def spread(self, candidates: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
        """count candidates far from each other (farthest-point sampling from a random start)."""
        chosen = [int(rng.integers(len(candidates)))]
        distance = np.linalg.norm(candidates - candidates[chosen[0]], axis=1)
        for _ in range(count - 1):
            jitter = rng.uniform(0.9, 1.0, len(candidates))  # spreads ties between equally far voxels
            chosen.append(int(np.argmax(distance * jitter)))
            distance = np.minimum(distance, np.linalg.norm(candidates - candidates[chosen[-1]], axis=1))
        return candidates[chosen]

    def far_target(self, position: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """A solid point that the camera sees far away: rays in random near-horizontal
        directions are marched through the grid; one of the farther hits is the target."""
        azimuth = rng.uniform(0, 2 * np.pi, DIRECTIONS_TRIED)
        elevation = rng.uniform(np.radians(-20), np.radians(10), DIRECTIONS_TRIED)
        directions = np.stack([np.cos(elevation) * np.cos(azimuth), np.sin(elevation),
                               np.cos(elevation) * np.sin(azimuth)], 1)
        steps = np.arange(1, int(2 * np.linalg.norm(self.shape)) + 1) * (self.voxel / 2)
        points = position + directions[:, None, :] * steps[None, :, None]
        inside = np.all((points >= self.low) & (points <= self.high), axis=2)
        cells = self.index(points.reshape(-1, 3)).reshape(points.shape)
        hit = self.solid[cells[..., 0], cells[..., 1], cells[..., 2]] & inside
        first = np.where(hit.any(axis=1), hit.argmax(axis=1), -1)
        if (first < 0).all():
            return (self.low + self.high) / 2
        reach = np.where(first >= 0, steps[np.maximum(first, 0)], 0.0)
        far = np.flatnonzero(reach >= np.quantile(reach[first >= 0], 0.75))
        pick = far[rng.integers(len(far))]
        return points[pick, first[pick]]


def _surface_samples(vertices: np.ndarray, faces: np.ndarray, spacing: float, rng: np.random.Generator,
                     chunk: int = 1 << 21):
    """Points on every triangle: one corner of each (a triangle within a voxel is then
    marked to within the one voxel that solid space grows by), and points spread over the
    bigger ones (walls, floors), about four per voxel face, so that every voxel they cross is
    marked. In chunks, to bound the memory for 15M triangles."""
    for start in range(0, len(faces), chunk):
        corners = vertices[faces[start : start + chunk]]
        a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
        yield a
        area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
        samples = np.where(area > 0.25 * spacing**2, np.ceil(area / (0.25 * spacing**2)), 0).astype(np.int64)
        owner = np.repeat(np.arange(len(samples)), samples)
        for first in range(0, len(owner), chunk):
            part = owner[first : first + chunk]
            u, v = rng.random(len(part), dtype=np.float32), rng.random(len(part), dtype=np.float32)
            flip = u + v > 1
            u, v = np.where(flip, 1 - u, u), np.where(flip, 1 - v, v)
            yield a[part] + u[:, None] * (b - a)[part] + v[:, None] * (c - a)[part]
