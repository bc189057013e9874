"""Composite objects that several scene kinds share: furniture, lamps, trees, bushes.
Each takes a resolution so that the scene can spend its triangle budget on tessellation."""

import numpy as np

from harness.scenes import geometry as g


def table(segments: int) -> g.Template:
    """A round bistro table, top at y = 0.76."""
    parts = g.MeshBuilder()
    parts.add(g.one(g.cylinder(segments), [0, 0.72, 0], [0.45, 0.04, 0.45]))
    parts.add(g.one(g.cylinder(max(3, segments // 2)), [0, 0.05, 0], [0.04, 0.67, 0.04]))
    parts.add(g.one(g.cylinder(segments), [0, 0, 0], [0.25, 0.05, 0.25]))
    return parts.template()


TABLE_TOP = 0.76


def chair(segments: int) -> g.Template:
    """A chair with its back towards -z."""
    parts = g.MeshBuilder()
    parts.add(g.one(g.box(), [0, 0.45, 0], [0.42, 0.04, 0.42]))
    parts.add(g.one(g.box(), [0, 0.72, -0.2], [0.42, 0.5, 0.03]))
    legs = np.array([[-0.18, 0, -0.18], [0.18, 0, -0.18], [-0.18, 0, 0.18], [0.18, 0, 0.18]])
    parts.add(g.instance(g.cylinder(segments), legs, [0.02, 0.45, 0.02]))
    return parts.template()


def umbrella(segments: int) -> g.Template:
    """A parasol for a table: pole and a flat cone canopy, 2.4 m high."""
    parts = g.MeshBuilder()
    parts.add(g.one(g.cylinder(max(3, segments // 2)), [0, 0, 0], [0.025, 2.4, 0.025]))
    parts.add(g.one(g.cylinder(segments, 0.03), [0, 2.0, 0], [1.4, 0.45, 1.4]))
    return parts.template()


def lamp_post(segments: int) -> g.Template:
    """A street lamp: pole, arm and lantern, 4.5 m high."""
    parts = g.MeshBuilder()
    parts.add(g.one(g.cylinder(segments, 0.6), [0, 0, 0], [0.08, 4.2, 0.08]))
    parts.add(g.one(g.cylinder(max(3, segments // 2)), [0, 4.2, 0], [0.03, 0.6, 0.03],
                    g.tilt(np.array([0.0]), np.array([np.pi / 2]))[0]))
    parts.add(g.one(g.sphere(max(3, segments // 2)), [0, 4.2, 0.6], [0.2, 0.28, 0.2]))
    return parts.template()


def waves(rng: np.random.Generator, count: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Random plane waves (directions, phases) that deformed() sums into lumps."""
    return rng.standard_normal((count, 3)), rng.uniform(0, 2 * np.pi, count)


def deformed(template: g.Template, lumps: tuple[np.ndarray, np.ndarray], amount: float) -> g.Template:
    """A lumpy copy (rocks, sculptures, cushions): radial displacement by the given waves."""
    directions, phases = lumps
    v = template.vertices.astype(np.float64)
    displacement = np.sin(v @ directions.T * 2.5 + phases).mean(axis=1)
    return g.Template((v * (1 + amount * displacement)[:, None]).astype(np.float32), template.faces)


def scatter_in_ellipsoids(rng: np.random.Generator, centers: np.ndarray, radii: np.ndarray, count: int) -> np.ndarray:
    """count points spread over the given ellipsoids (crowns, bushes), denser to the outside
    where real foliage is."""
    owner = rng.integers(0, len(centers), count)
    direction = rng.standard_normal((count, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    depth = rng.uniform(0.6, 1.0, (count, 1)) ** 0.5
    return (centers[owner] + direction * depth * radii[owner]).astype(np.float32)


def trees(
    rng: np.random.Generator,
    bases: np.ndarray,
    heights: np.ndarray,
    wood_budget: int,
    leaf_budget: int,
    leaf_size: float = 0.1,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Trunks, branches and a crown of individual leaves for each base point: the thin,
    overlapping leaf geometry is what makes foliage hard for a BVH."""
    n = len(bases)
    parts = []
    trunk, trunks = g.fit(wood_budget // 2, n, lambda s: g.cylinder(s, 0.5), range(5, 256))
    which = np.arange(trunks) % n
    radii = 0.03 * heights[which] * rng.uniform(0.8, 1.2, trunks)
    parts.append(g.instance(trunk, bases[which], np.stack([radii, heights[which], radii], 1)))

    branch, branches = g.fit(wood_budget // 2, 8 * n, lambda s: g.cylinder(s, 0.3), range(3, 128))
    which = rng.integers(0, n, branches)
    start = bases[which] + np.stack([np.zeros(branches), heights[which] * rng.uniform(0.45, 0.85, branches),
                                     np.zeros(branches)], 1)
    length = heights[which] * rng.uniform(0.2, 0.4, branches)
    thickness = 0.012 * heights[which]
    rotation = g.tilt(rng.uniform(0, 2 * np.pi, branches), rng.uniform(0.6, 1.2, branches))
    parts.append(g.instance(branch, start, np.stack([thickness, length, thickness], 1), rotation))

    # Foliage is many simple leaves (about 5 triangles each), not a few finely tessellated ones.
    leaf, leaves = g.fit(leaf_budget, leaf_budget // 5, g.leaf, range(1, 8))
    crowns = bases + np.stack([np.zeros(n), 0.72 * heights, np.zeros(n)], 1)
    crown_radii = np.stack([0.3 * heights, 0.25 * heights, 0.3 * heights], 1)
    positions = scatter_in_ellipsoids(rng, crowns, crown_radii, leaves)
    sizes = rng.uniform(0.7, 1.3, (leaves, 1)) * leaf_size
    parts.append(g.instance(leaf, positions, sizes, g.random_rotations(rng, leaves)))
    return parts


def bushes(rng: np.random.Generator, centers: np.ndarray, radius: float, leaf_budget: int,
           leaf_size: float = 0.06) -> tuple[np.ndarray, np.ndarray]:
    """Spherical clumps of leaves (potted plants, hedges)."""
    leaf, leaves = g.fit(leaf_budget, leaf_budget // 5, g.leaf, range(1, 8))
    radii = np.full((len(centers), 3), radius)
    positions = scatter_in_ellipsoids(rng, centers, radii, leaves)
    return g.instance(leaf, positions, rng.uniform(0.7, 1.3, (leaves, 1)) * leaf_size,
                      g.random_rotations(rng, leaves))


def pick(rng: np.random.Generator, candidates: np.ndarray, count: int) -> np.ndarray:
    """count of the candidate slots in random order; slots repeat only when count exceeds them."""
    return candidates[np.resize(rng.permutation(len(candidates)), count)]
