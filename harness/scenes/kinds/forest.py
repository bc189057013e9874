"""An autumn forest in the spirit of Red Autumn Forest: hilly terrain, hundreds of trees
whose crowns are millions of small thin leaves, grass blades, fallen leaves and rocks:
almost all triangles are tiny, thin and overlapping."""

import numpy as np

from harness.scenes import geometry as g
from harness.scenes import props

KIND = "forest"
VERSION = 1
DESCRIPTION = "hilly forest: trees with leaf crowns, grass blades, fallen leaves, rocks (red_autumn_forest)"

SIZE = 120.0  # the terrain spans x, z in [0, 120]


class Terrain:
    """A smooth height field: a sum of a few random plane waves."""

    def __init__(self, rng: np.random.Generator):
        angle = rng.uniform(0, 2 * np.pi, 6)
        wavelength = rng.uniform(15.0, 60.0, 6)
        self.directions = np.stack([np.cos(angle), np.sin(angle)], 1) * (2 * np.pi / wavelength)[:, None]
        self.amplitudes = rng.uniform(0.4, 2.5, 6)
        self.phases = rng.uniform(0, 2 * np.pi, 6)

    def height(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        phase = np.outer(x, self.directions[:, 0]) + np.outer(z, self.directions[:, 1]) + self.phases
        return (np.sin(phase) @ self.amplitudes).astype(np.float32)

    def on_ground(self, points: np.ndarray) -> np.ndarray:
        points = points.copy()
        points[:, 1] += self.height(points[:, 0], points[:, 2])
        return points

    def mesh(self, budget: int) -> tuple[np.ndarray, np.ndarray]:
        cells = max(4, int(np.sqrt(budget / 2)))
        axis = np.linspace(0.0, SIZE, cells + 1)
        x, z = np.meshgrid(axis, axis, indexing="ij")
        vertices = np.stack([x.ravel(), self.height(x.ravel(), z.ravel()), z.ravel()], 1).astype(np.float32)
        i, j = np.meshgrid(np.arange(cells), np.arange(cells), indexing="ij")
        a = (i * (cells + 1) + j).ravel()
        b, c, d = a + 1, a + cells + 2, a + cells + 1
        faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
        return vertices, faces


def generate(triangles: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.Generator(np.random.PCG64(seed))
    terrain = Terrain(rng)
    builder = g.MeshBuilder()
    builder.add(terrain.mesh(max(32, triangles // 20)))
    budget = g.remaining(triangles, builder)

    lumps = props.waves(rng)
    rock, rocks = g.fit(int(0.05 * budget), g.preferred(200, triangles, 4), g.sphere, range(3, 256))
    rock_at = terrain.on_ground(g.uniform(rng, rocks, [2, -0.3, 2], [SIZE - 2, -0.1, SIZE - 2]))
    builder.add(g.instance(props.deformed(rock, lumps, 0.25), rock_at, rng.uniform(0.2, 1.2, (rocks, 1)) * [1.0, 0.6, 1.0],
                           g.random_rotations(rng, rocks)))

    blade, blades = g.fit(int(0.22 * budget), int(0.22 * budget) // 3, g.blade, range(1, 4))
    blade_at = terrain.on_ground(g.uniform(rng, blades, [0, 0, 0], [SIZE, 0, SIZE]))
    builder.add(g.instance(blade, blade_at, rng.uniform(0.5, 1.5, (blades, 1)) * [0.04, 0.4, 0.04],
                           g.tilt(rng.uniform(0, 2 * np.pi, blades), rng.uniform(0.0, 0.5, blades))))

    fallen, fallen_count = g.fit(int(0.03 * budget), int(0.03 * budget) // 5, g.leaf, range(1, 8))
    fallen_at = terrain.on_ground(g.uniform(rng, fallen_count, [0, 0.02, 0], [SIZE, 0.05, SIZE]))
    builder.add(g.instance(fallen, fallen_at, rng.uniform(0.06, 0.12, (fallen_count, 1)),
                           g.tilt(rng.uniform(0, 2 * np.pi, fallen_count), rng.uniform(1.3, 1.8, fallen_count))))

    trees = min(g.preferred(150, triangles, 12), 600)
    tree_bases = terrain.on_ground(g.uniform(rng, trees, [4, -0.2, 4], [SIZE - 4, -0.2, SIZE - 4]))
    wood = int(0.1 * budget)
    for part in props.trees(rng, tree_bases, rng.uniform(8.0, 18.0, trees), wood,
                            g.remaining(triangles, builder) - wood, leaf_size=0.25):
        builder.add(part)
    return builder.build()
