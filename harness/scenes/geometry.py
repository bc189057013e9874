"""Vectorized building blocks for procedural scenes.

A scene is assembled from unit templates (box, cylinder, sphere, leaf, ...) instanced
thousands to millions of times with per-instance scale, rotation and translation, all
in numpy: generating 15M triangles must take seconds, so nothing loops per object.
Conventions: metres, +Y up, the ground at y = 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class Template:
    """A unit mesh to instance; vertices float32 (V, 3), faces int64 (F, 3)."""

    vertices: np.ndarray
    faces: np.ndarray

    @property
    def triangles(self) -> int:
        return len(self.faces)


def box() -> Template:
    """The unit cube [-0.5, 0.5]^3 (12 triangles)."""
    corners = np.array(
        [[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)], dtype=np.float32
    )
    faces = np.array(
        [
            [0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5],  # -x, +x
            [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],  # -y, +y
            [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3],  # -z, +z
        ]
    )
    return Template(corners, faces)


def cylinder(segments: int, top_scale: float = 1.0) -> Template:
    """Radius 1, y from 0 to 1, capped; 0 < top_scale < 1 tapers it (trunks, bottles).
    4 * segments triangles."""
    if top_scale <= 0.0:
        raise ValueError("top_scale must be positive: a pointed top has zero-area triangles")
    angles = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    ring = np.stack([np.cos(angles), np.zeros(segments), np.sin(angles)], axis=1)
    top = ring * [top_scale, 1.0, top_scale] + [0.0, 1.0, 0.0]
    vertices = np.concatenate([ring, top, [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0]]]).astype(np.float32)
    i = np.arange(segments)
    j = (i + 1) % segments
    bottom_center, top_center = 2 * segments, 2 * segments + 1
    faces = np.concatenate(
        [
            np.stack([i, segments + i, segments + j], axis=1),
            np.stack([i, segments + j, j], axis=1),
            np.stack([np.full(segments, bottom_center), j, i], axis=1),
            np.stack([np.full(segments, top_center), segments + i, segments + j], axis=1),
        ]
    )
    return Template(vertices, faces)


def sphere(rings: int) -> Template:
    """Unit-radius latitude/longitude sphere, 2*rings segments: 4*rings*(rings-1) triangles."""
    segments = 2 * rings
    theta = np.linspace(0.0, np.pi, rings + 1)[1:-1]
    phi = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    body = np.stack([np.sin(t) * np.cos(p), np.cos(t), np.sin(t) * np.sin(p)], axis=-1).reshape(-1, 3)
    vertices = np.concatenate([body, [[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]]]).astype(np.float32)
    north, south = len(body), len(body) + 1
    r, s = np.meshgrid(np.arange(rings - 2), np.arange(segments), indexing="ij")
    a = r * segments + s
    b = r * segments + (s + 1) % segments
    c, d = a + segments, b + segments
    quads = np.concatenate([np.stack([a, c, d], -1).reshape(-1, 3), np.stack([a, d, b], -1).reshape(-1, 3)])
    s = np.arange(segments)
    last = (rings - 2) * segments
    caps = np.concatenate(
        [
            np.stack([np.full(segments, north), (s + 1) % segments, s], axis=1),
            np.stack([np.full(segments, south), last + s, last + (s + 1) % segments], axis=1),
        ]
    )
    return Template(vertices, np.concatenate([quads, caps]))


def torus(segments: int, tube_radius: float = 0.3) -> Template:
    """Major radius 1 in the xz plane; segments x segments/2 quads."""
    minor = max(3, segments // 2)
    u = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    v = np.linspace(0.0, 2.0 * np.pi, minor, endpoint=False)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    radius = 1.0 + tube_radius * np.cos(vv)
    vertices = np.stack([radius * np.cos(uu), tube_radius * np.sin(vv), radius * np.sin(uu)], -1)
    i, j = np.meshgrid(np.arange(segments), np.arange(minor), indexing="ij")
    a = i * minor + j
    b = ((i + 1) % segments) * minor + j
    c = ((i + 1) % segments) * minor + (j + 1) % minor
    d = i * minor + (j + 1) % minor
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return Template(vertices.reshape(-1, 3).astype(np.float32), faces)


def _strip(left: np.ndarray, right: np.ndarray) -> Template:
    """Triangles between two polylines whose last points coincide (a pointed tip); the
    tip's zero-area triangle is left out: 2 * (len - 1) - 1 triangles."""
    vertices = np.stack([left, right], axis=1).reshape(-1, 3).astype(np.float32)
    k = np.arange(len(left) - 1)
    faces = np.stack(
        [np.stack([2 * k, 2 * k + 1, 2 * k + 3], axis=1), np.stack([2 * k, 2 * k + 3, 2 * k + 2], axis=1)], axis=1
    ).reshape(-1, 3)
    return Template(vertices, faces[:-1])


def leaf(segments: int) -> Template:
    """A flat, slightly cupped leaf in the xy plane from its stem at the origin to its tip
    at y = 1: 2 * segments - 1 thin triangles."""
    y = np.linspace(0.0, 1.0, segments + 1)
    half_width = 0.35 * np.sin(np.pi * y) + 0.03 * (1.0 - y)
    cup = 0.08 * np.sin(np.pi * y)
    return _strip(np.stack([-half_width, y, cup], axis=1), np.stack([half_width, y, cup], axis=1))


def blade(segments: int) -> Template:
    """A grass blade: a tapering strip bending towards +z, 2 * segments - 1 triangles."""
    y = np.linspace(0.0, 1.0, segments + 1)
    half_width = 0.5 * (1.0 - y)
    bend = 0.3 * y**2
    return _strip(np.stack([-half_width, y, bend], axis=1), np.stack([half_width, y, bend], axis=1))


def _matrices(rows: list[list[np.ndarray]]) -> np.ndarray:
    """(n, 3, 3) rotations from a 3 x 3 nested list of (n,) arrays; built component-major,
    since numpy is slow on many tiny (3, 3) blocks."""
    return np.moveaxis(np.array(rows, dtype=np.float32), -1, 0)


def yaw(angles: np.ndarray) -> np.ndarray:
    """Rotations about +Y, (n, 3, 3)."""
    c, s = np.cos(angles), np.sin(angles)
    o, z = np.ones_like(c), np.zeros_like(c)
    return _matrices([[c, z, s], [z, o, z], [-s, z, c]])


def tilt(yaw_angles: np.ndarray, pitch_angles: np.ndarray) -> np.ndarray:
    """Rotation about +X by pitch, then about +Y by yaw, (n, 3, 3): orients leaves and branches."""
    c1, s1 = np.cos(yaw_angles), np.sin(yaw_angles)
    c2, s2 = np.cos(pitch_angles), np.sin(pitch_angles)
    return _matrices([[c1, s1 * s2, s1 * c2], [np.zeros_like(c1), c2, -s2], [-s1, c1 * s2, c1 * c2]])


def random_rotations(rng: np.random.Generator, n: int) -> np.ndarray:
    """Uniformly random rotations (normalized Gaussian quaternions), (n, 3, 3)."""
    w, x, y, z = rng.standard_normal((4, n)).astype(np.float32)
    norm = np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    return _matrices([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def instance(
    template: Template,
    translations: np.ndarray,
    scales: np.ndarray | float = 1.0,
    rotations: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Places len(translations) copies: v' = R (s * v) + t. Scales follow numpy broadcasting
    to (n, 3): a scalar, one (3,) size for all, (n, 1) uniform per copy, or (n, 3).
    Rotations are (n, 3, 3) or None."""
    n = len(translations)
    scales = np.broadcast_to(np.asarray(scales, dtype=np.float32), (n, 3))
    vertices = template.vertices[None, :, :] * scales[:, None, :]
    if rotations is not None:
        vertices = vertices @ np.asarray(rotations, dtype=np.float32).transpose(0, 2, 1)
    vertices += np.asarray(translations, dtype=np.float32)[:, None, :]
    offsets = np.arange(n, dtype=np.int64)[:, None, None] * len(template.vertices)
    faces = template.faces[None, :, :] + offsets
    return vertices.reshape(-1, 3), faces.reshape(-1, 3)


def fit(budget: int, preferred_count: int, make: Callable[[int], Template], resolutions: range) -> tuple[Template, int]:
    """The finest template whose preferred_count copies fit the triangle budget, and the
    count of copies that then fills the budget: tessellation and object count both grow
    with the budget, and the total lands within one copy of it. Templates grow with their
    resolution, so a galloping search from the coarsest finds it while building only
    templates of about the chosen size."""

    def fits(index: int) -> bool:
        return make(resolutions[index]).triangles * max(1, preferred_count) <= budget

    low, step = 0, 1  # resolutions[low] fits, or is the coarsest and taken anyway
    while low + step < len(resolutions) and fits(low + step):
        low += step
        step *= 2
    high = min(low + step, len(resolutions)) - 1  # the first that does not fit is above it
    while low < high:
        middle = (low + high + 1) // 2
        if fits(middle):
            low = middle
        else:
            high = middle - 1
    chosen = make(resolutions[low])
    return chosen, max(1, round(budget / chosen.triangles))


def preferred(base_count: float, triangles: int, minimum: int = 1) -> int:
    """Object counts grow with the square root of the budget (the rest goes to tessellation)."""
    return max(minimum, round(base_count * np.sqrt(triangles / 1e6)))


@dataclass
class MeshBuilder:
    """Collects instanced parts and concatenates them into one indexed mesh."""

    parts: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)

    @property
    def triangles(self) -> int:
        return sum(len(faces) for _, faces in self.parts)

    def add(self, part: tuple[np.ndarray, np.ndarray]) -> None:
        self.parts.append(part)

    def template(self) -> Template:
        """The collected parts as one template, to instance composite objects (a table)."""
        vertices, faces = self.build()
        return Template(vertices, faces.astype(np.int64))

    def build(self) -> tuple[np.ndarray, np.ndarray]:
        offsets = np.cumsum([0] + [len(vertices) for vertices, _ in self.parts[:-1]])
        vertices = np.concatenate([v for v, _ in self.parts]).astype(np.float32, copy=False)
        faces = np.concatenate([f + offset for (_, f), offset in zip(self.parts, offsets)])
        if len(vertices) >= 2**31:
            raise ValueError("scene too large for 32-bit vertex indices")
        return vertices, faces.astype(np.int32)


def one(template: Template, position, scale=1.0, rotation: np.ndarray | None = None):
    """A single placed copy of a template (fixed structure, parts of composite objects)."""
    rotations = None if rotation is None else np.asarray(rotation, dtype=np.float32)[None]
    return instance(template, np.asarray([position], dtype=np.float32), scale, rotations)


def wall_with_windows(center, size, along: int, windows: int, window_width: float, sill: float, head: float):
    """A wall box (`size`, centred at `center`, standing on y = center.y - size.y / 2) with
    `windows` evenly spaced openings `window_width` wide from height `sill` to `head` along
    axis `along` (0 = x, 2 = z): the pieces as (center, size) pairs. Closed rooms see
    nothing of the sky, the only light the path tracer has."""
    center, size = np.asarray(center, dtype=np.float64), np.asarray(size, dtype=np.float64)
    floor, length = center[1] - size[1] / 2, size[along]
    start = center[along] - length / 2
    pier = (length - windows * window_width) / (windows + 1)
    if pier <= 0 or not 0 < sill < head < size[1]:
        raise ValueError("the windows do not fit in the wall")

    def piece(lo: float, hi: float, bottom: float, top: float):
        c, s = center.copy(), size.copy()
        c[along], s[along] = (lo + hi) / 2, hi - lo
        c[1], s[1] = floor + (bottom + top) / 2, top - bottom
        return c, s

    pieces = [piece(start, start + length, 0.0, sill), piece(start, start + length, head, size[1])]
    for k in range(windows + 1):
        lo = start + k * (pier + window_width)
        pieces.append(piece(lo, lo + pier, sill, head))
    return pieces


def uniform(rng: np.random.Generator, n: int, low, high) -> np.ndarray:
    """n points uniformly in the axis-aligned box [low, high], float32 (n, 3)."""
    return rng.uniform(np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64), (n, 3)).astype(np.float32)


def remaining(total: int, builder: MeshBuilder) -> int:
    """Triangles still to place so that the scene lands on its requested total."""
    return max(0, total - builder.triangles)


def bounds(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Min and max corner of the vertices that faces use (as the core computes them)."""
    used = np.zeros(len(vertices), dtype=bool)
    used[np.asarray(faces).ravel()] = True
    return vertices[used].min(0), vertices[used].max(0)
