"""A small, densely furnished living room in the spirit of Lynxsdesign's interior: most
triangles sit in a few very finely tessellated objects (sculptures, cushions, a sofa)
next to a shag rug of millions of fibres, bookshelves and plants: triangle sizes span
orders of magnitude within a few metres."""

import numpy as np

from harness.scenes import geometry as g
from harness.scenes import props

KIND = "dense_room"
VERSION = 2  # 2: two windows in the wall at x = width
DESCRIPTION = "small living room: high-poly sculptures, sofa, cushions, shag rug, books, plants (lynxsdesign)"

ROOM = np.array([7.0, 3.0, 6.0])


def generate(triangles: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.Generator(np.random.PCG64(seed))
    builder = g.MeshBuilder()
    width, height, depth = ROOM
    for center, size in [([width / 2, -0.05, depth / 2], [width, 0.1, depth]),
                         ([width / 2, height + 0.05, depth / 2], [width, 0.1, depth]),
                         ([width / 2, height / 2, -0.05], [width, height, 0.1]),
                         ([-0.05, height / 2, depth / 2], [0.1, height, depth]),
                         *g.wall_with_windows([width + 0.05, height / 2, depth / 2], [0.1, height, depth], 2, 2,
                                              1.6, 0.8, 2.4),
                         ([width / 2, height / 2, depth + 0.05], [width, height, 0.1])]:
        builder.add(g.one(g.box(), center, size))
    for shelf_y in (0.4, 0.8, 1.2, 1.6, 2.0):  # a wall of shelves along z = 0
        builder.add(g.one(g.box(), [width / 2, shelf_y, 0.2], [width - 1.0, 0.03, 0.35]))
    budget = g.remaining(triangles, builder)
    lumps = props.waves(rng)

    # The sofa: a few lumpy, very finely tessellated cushions and its body.
    cushion, cushions = g.fit(int(0.12 * budget), 6, g.sphere, range(4, 1024))
    cushion_at = np.stack([np.resize(np.linspace(2.2, 4.8, 3), cushions), np.full(cushions, 0.55),
                           np.resize(np.repeat([4.9, 5.4], 3), cushions)], 1)
    builder.add(g.instance(props.deformed(cushion, lumps, 0.06), cushion_at, [0.45, 0.18, 0.35], g.yaw(rng.uniform(-0.2, 0.2, cushions))))
    body, _ = g.fit(int(0.04 * budget), 1, g.sphere, range(4, 2048))
    builder.add(g.one(props.deformed(body, lumps, 0.03), [3.5, 0.3, 5.2], [1.7, 0.3, 0.6]))

    # Sculptures on plinths: the highest-poly objects of the room.
    sculpture, sculptures = g.fit(int(0.22 * budget), 5, g.torus, range(8, 2048))
    sculpture_at = g.uniform(rng, sculptures, [0.8, 1.2, 1.5], [width - 0.8, 1.2, depth - 2.0])
    sculpture_size = rng.uniform(0.15, 0.35, sculptures)
    builder.add(g.instance(props.deformed(sculpture, lumps, 0.15), sculpture_at, sculpture_size[:, None],
                           g.random_rotations(rng, sculptures)))
    plinth, _ = g.fit(int(0.01 * budget), sculptures, g.cylinder, range(8, 1024))
    # A plinth reaches up to its sculpture (a torus reaches 1.3 of its size from its centre).
    plinth_height = sculpture_at[:, 1] - 1.1 * sculpture_size
    builder.add(g.instance(plinth, sculpture_at * [1, 0, 1], np.stack(
        [np.full(sculptures, 0.2), plinth_height, np.full(sculptures, 0.2)], 1)))

    vase, vases = g.fit(int(0.08 * budget), g.preferred(40, triangles, 4), lambda s: g.cylinder(s, 0.6),
                        range(8, 2048))
    shelf = rng.integers(0, 5, vases)
    vase_at = np.stack([rng.uniform(0.7, width - 0.7, vases), 0.415 + 0.4 * shelf, rng.uniform(0.1, 0.3, vases)], 1)
    builder.add(g.instance(vase, vase_at, rng.uniform(0.5, 1.0, (vases, 1)) * [0.08, 0.25, 0.08]))

    books = max(1, int(0.1 * budget) // 12)
    shelf = rng.integers(0, 5, books)
    book_size = np.stack([rng.uniform(0.02, 0.06, books), rng.uniform(0.18, 0.32, books),
                          rng.uniform(0.14, 0.24, books)], 1)
    book_at = np.stack([rng.uniform(0.6, width - 0.6, books), 0.415 + 0.4 * shelf + book_size[:, 1] / 2,
                        np.full(books, 0.2)], 1)
    builder.add(g.instance(g.box(), book_at, book_size, g.yaw(rng.uniform(-0.1, 0.1, books))))

    plant_at = np.array([[0.5, 0.0, depth - 0.5], [width - 0.5, 0.0, depth - 0.5], [width - 0.5, 0.0, 2.5]])
    pot, _ = g.fit(int(0.01 * budget), len(plant_at), lambda s: g.cylinder(s, 1.3), range(8, 1024))
    builder.add(g.instance(pot, plant_at, [0.2, 0.45, 0.2]))
    builder.add(props.bushes(rng, plant_at + [0, 1.0, 0], 0.5, int(0.16 * budget), leaf_size=0.08))

    # The shag rug fills the rest: one thin bent blade per fibre.
    fibre, fibres = g.fit(g.remaining(triangles, builder), g.remaining(triangles, builder) // 3, g.blade,
                          range(1, 4))
    fibre_at = g.uniform(rng, fibres, [1.5, 0.0, 1.8], [width - 1.5, 0.0, depth - 1.4])
    builder.add(g.instance(fibre, fibre_at, [0.01, 0.04, 0.01], g.tilt(rng.uniform(0, 2 * np.pi, fibres),
                                                                        rng.uniform(0.0, 0.6, fibres))))
    return builder.build()
