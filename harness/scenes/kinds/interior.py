"""A restaurant interior in the spirit of Lumberyard Bistro (interior): one large room with
beams and pillars, a bar with bottle shelves, tables and chairs, and many small objects
(tableware, bottles, clutter) whose tessellation grows with the triangle budget."""

import numpy as np

from harness.scenes import geometry as g
from harness.scenes import props

KIND = "interior"
VERSION = 2  # 2: windows along the front wall
DESCRIPTION = "restaurant room: bar, shelves, tables, chairs, many small objects (bistro_int)"

ROOM = np.array([24.0, 4.5, 14.0])


def _structure(builder: g.MeshBuilder) -> None:
    width, height, depth = ROOM
    builder.add(g.one(g.box(), [width / 2, -0.05, depth / 2], [width + 0.4, 0.1, depth + 0.4]))
    builder.add(g.one(g.box(), [width / 2, height + 0.05, depth / 2], [width + 0.4, 0.1, depth + 0.4]))
    # Street windows along the front wall let the sky in.
    for center, size in [
        *g.wall_with_windows([width / 2, height / 2, -0.1], [width + 0.4, height, 0.2], 0, 5, 3.0, 0.9, 3.4),
        ([width / 2, height / 2, depth + 0.1], [width + 0.4, height, 0.2]),
        ([-0.1, height / 2, depth / 2], [0.2, height, depth]),
        ([width + 0.1, height / 2, depth / 2], [0.2, height, depth]),
    ]:
        builder.add(g.one(g.box(), center, size))
    beams_x = np.arange(2.0, width, 2.0, dtype=np.float32)
    builder.add(g.instance(g.box(), np.stack([beams_x, np.full_like(beams_x, height - 0.2),
                                              np.full_like(beams_x, depth / 2)], 1), [0.25, 0.35, depth]))
    pillars = np.array([[6.0, 0.0, 5.0], [12.0, 0.0, 5.0], [18.0, 0.0, 5.0], [6.0, 0.0, 9.0], [18.0, 0.0, 9.0]])
    builder.add(g.instance(g.cylinder(24), pillars, [0.25, height, 0.25]))
    builder.add(g.one(g.box(), [8.0, 0.55, 12.2], [12.0, 1.1, 0.8]))  # bar counter
    for shelf_y in (1.2, 1.6, 2.0, 2.4):
        builder.add(g.one(g.box(), [8.0, shelf_y, 13.65], [12.0, 0.04, 0.5]))


def generate(triangles: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.Generator(np.random.PCG64(seed))
    builder = g.MeshBuilder()
    _structure(builder)
    budget = g.remaining(triangles, builder)
    width, height, depth = ROOM

    table_template, table_count = g.fit(int(0.12 * budget), min(g.preferred(60, triangles, 4), 150), props.table,
                                        range(6, 4096))
    tables = g.uniform(rng, table_count, [1.5, 0.0, 1.5], [width - 1.5, 0.0, depth - 3.5])
    builder.add(g.instance(table_template, tables, 1.0, g.yaw(rng.uniform(0, 2 * np.pi, table_count))))

    chair_template, chair_count = g.fit(int(0.13 * budget), 3 * table_count, props.chair, range(3, 2048))
    around = np.arange(chair_count) % table_count
    angle = (np.arange(chair_count) // table_count) * (np.pi / 2) + rng.uniform(-0.3, 0.3, chair_count)
    chairs = tables[around] + np.stack([0.75 * np.cos(angle), np.zeros(chair_count), 0.75 * np.sin(angle)], 1)
    # Chairs face their table: their back (-z in the template) points away from it.
    builder.add(g.instance(chair_template, chairs, 1.0, g.yaw(np.pi / 2 - angle)))

    on_tables = dict(low=[-0.35, props.TABLE_TOP, -0.35], high=[0.35, props.TABLE_TOP, 0.35])
    plate_template, plates = g.fit(int(0.1 * budget), g.preferred(800, triangles, 8), g.cylinder, range(6, 512))
    plate_positions = tables[rng.integers(0, table_count, plates)] + g.uniform(rng, plates, **on_tables)
    builder.add(g.instance(plate_template, plate_positions, [0.11, 0.015, 0.11]))

    glass_template, glasses = g.fit(int(0.15 * budget), g.preferred(1200, triangles, 8),
                                    lambda s: g.cylinder(s, 1.3), range(5, 512))
    glass_positions = tables[rng.integers(0, table_count, glasses)] + g.uniform(rng, glasses, **on_tables)
    builder.add(g.instance(glass_template, glass_positions, [0.03, 0.14, 0.03]))

    bottle_template, bottles = g.fit(int(0.2 * budget), g.preferred(1500, triangles, 8),
                                     lambda s: g.cylinder(s, 0.35), range(5, 512))
    shelf = rng.integers(0, 5, bottles)
    bottle_positions = np.stack([rng.uniform(2.2, 13.8, bottles),
                                 np.choose(shelf, [1.22, 1.62, 2.02, 2.42, 1.1]),
                                 np.where(shelf < 4, rng.uniform(13.5, 13.8, bottles), rng.uniform(11.9, 12.5, bottles))], 1)
    bottle_sizes = rng.uniform(0.8, 1.3, (bottles, 1)) * [0.04, 0.3, 0.04]
    builder.add(g.instance(bottle_template, bottle_positions, bottle_sizes))

    lamp_template, lamps = g.fit(int(0.1 * budget), g.preferred(80, triangles, 4), g.sphere, range(4, 256))
    lamp_positions = g.uniform(rng, lamps, [1.0, height - 1.3, 1.0], [width - 1.0, height - 0.9, depth - 1.0])
    builder.add(g.instance(lamp_template, lamp_positions, 0.18))
    cord_template = g.cylinder(4)
    builder.add(g.instance(cord_template, lamp_positions, np.stack(
        [np.full(lamps, 0.006), height - lamp_positions[:, 1], np.full(lamps, 0.006)], 1)))

    # Clutter (cutlery, menus, napkins): tiny randomly rotated boxes fill the rest.
    clutter = max(1, g.remaining(triangles, builder) // 12)
    clutter_positions = tables[rng.integers(0, table_count, clutter)] + g.uniform(rng, clutter, **on_tables)
    clutter_sizes = rng.uniform(0.01, 0.2, (clutter, 3)) * [1.0, 0.1, 0.3]
    builder.add(g.instance(g.box(), clutter_positions, clutter_sizes, g.random_rotations(rng, clutter)))
    return builder.build()
