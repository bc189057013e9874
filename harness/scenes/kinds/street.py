"""An exterior street in the spirit of Lumberyard Bistro (exterior): two rows of buildings
with window frames, balconies and awnings along a cobbled street, street lamps, café
tables with parasols, and trees."""

import numpy as np

from harness.scenes import geometry as g
from harness.scenes import props

KIND = "street"
VERSION = 1
DESCRIPTION = "street: facades with windows and balconies, cobblestones, lamps, cafés, trees (bistro_ext)"

LENGTH = 160.0
HALF_STREET = 6.0  # the roadway spans z in [-6, 6]
SIDEWALK = 3.0
DEPTH = 12.0  # of the buildings


def _buildings(rng: np.random.Generator) -> np.ndarray:
    """One row per building along both sides of the street: x start, width, height, side (+1 or -1)."""
    rows = []
    for side in (1.0, -1.0):
        widths = rng.uniform(8.0, 14.0, 20)
        starts = np.concatenate([[0.0], np.cumsum(widths)[:-1]])
        keep = starts + widths <= LENGTH
        rows.append(np.stack([starts[keep], widths[keep], rng.uniform(10.0, 20.0, keep.sum()),
                              np.full(keep.sum(), side)], 1))
    return np.concatenate(rows)


def _window(mullions: int) -> g.Template:
    """A window frame 1.2 x 1.6 m with a sill, a pane and a grid of mullions (the facade is z = 0,
    the window sticks out towards -z)."""
    parts = g.MeshBuilder()
    for center, size in [([0, 0.8, 0], [1.3, 0.08, 0.12]), ([0, -0.8, 0], [1.4, 0.1, 0.25]),
                         ([-0.6, 0, 0], [0.08, 1.6, 0.12]), ([0.6, 0, 0], [0.08, 1.6, 0.12]),
                         ([0, 0, 0.02], [1.2, 1.6, 0.02])]:
        parts.add(g.one(g.box(), center, size))
    inner = np.linspace(-0.6, 0.6, mullions + 2)[1:-1]
    if len(inner):
        parts.add(g.instance(g.box(), np.stack([inner, np.zeros_like(inner), np.zeros_like(inner)], 1),
                             [0.03, 1.6, 0.05]))
        parts.add(g.instance(g.box(), np.stack([np.zeros_like(inner), inner * 1.33, np.zeros_like(inner)], 1),
                             [1.2, 0.03, 0.05]))
    return parts.template()


def _balcony(bars: int) -> g.Template:
    """A 2.4 m balcony slab with a railing of bars, sticking out towards -z."""
    parts = g.MeshBuilder()
    parts.add(g.one(g.box(), [0, 0, -0.5], [2.4, 0.12, 1.0]))
    parts.add(g.one(g.box(), [0, 1.0, -0.98], [2.4, 0.05, 0.05]))
    x = np.linspace(-1.15, 1.15, bars)
    parts.add(g.instance(g.cylinder(6), np.stack([x, np.zeros(bars), np.full(bars, -0.98)], 1), [0.015, 1.0, 0.015]))
    return parts.template()


def generate(triangles: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.Generator(np.random.PCG64(seed))
    builder = g.MeshBuilder()
    buildings = _buildings(rng)
    start, width, height, side = buildings.T
    facade_z = side * (HALF_STREET + SIDEWALK)
    centers = np.stack([start + width / 2, height / 2, facade_z + side * DEPTH / 2], 1)
    builder.add(g.instance(g.box(), centers, np.stack([width - 0.1, height, np.full_like(width, DEPTH)], 1)))
    builder.add(g.one(g.box(), [LENGTH / 2, -0.1, 0], [LENGTH, 0.2, 2 * (HALF_STREET + SIDEWALK + DEPTH)]))
    for s in (1.0, -1.0):  # sidewalks
        builder.add(g.one(g.box(), [LENGTH / 2, 0.08, s * (HALF_STREET + SIDEWALK / 2)], [LENGTH, 0.16, SIDEWALK]))
    budget = g.remaining(triangles, builder)

    # Window slots: a grid on every facade, above the shop fronts on the ground floor.
    floors = np.arange(1, 7)
    slots = []
    for b_start, b_width, b_height, b_side in buildings:
        columns = np.arange(1.5, b_width - 1.0, 2.5)
        x, y = np.meshgrid(b_start + columns, 1.8 + 3.0 * floors[3.0 * floors + 2.5 < b_height], indexing="ij")
        z = np.full(x.size, b_side * (HALF_STREET + SIDEWALK))
        slots.append(np.stack([x.ravel(), y.ravel(), z, np.full(x.size, b_side)], 1))
    slots = np.concatenate(slots)
    window, windows = g.fit(int(0.3 * budget), len(slots), _window, range(0, 64))
    chosen = props.pick(rng, slots, windows)
    facing = g.yaw(np.where(chosen[:, 3] > 0, 0.0, np.pi))
    builder.add(g.instance(window, chosen[:, :3], 1.0, facing))

    balcony, balconies = g.fit(int(0.08 * budget), len(slots) // 4, _balcony, range(4, 512))
    chosen = props.pick(rng, slots, balconies)
    builder.add(g.instance(balcony, chosen[:, :3] - [0, 0.9, 0], 1.0, g.yaw(np.where(chosen[:, 3] > 0, 0.0, np.pi))))

    # Awnings over the shop fronts: flattened, tilted domes.
    awning, awnings = g.fit(int(0.05 * budget), 2 * len(buildings), g.sphere, range(3, 128))
    shop = rng.integers(0, len(buildings), awnings)
    x = start[shop] + rng.uniform(0.2, 0.8, awnings) * width[shop]
    z = side[shop] * (HALF_STREET + SIDEWALK - 0.7)
    builder.add(g.instance(awning, np.stack([x, np.full(awnings, 3.0), z], 1), [1.8, 0.15, 0.8],
                           g.tilt(np.zeros(awnings), side[shop] * 0.3)))

    lamp, lamps = g.fit(int(0.06 * budget), 2 * int(LENGTH / 10), props.lamp_post, range(6, 1024))
    lamp_x = np.resize(np.arange(5.0, LENGTH, 10.0), lamps)
    lamp_side = np.where(np.arange(lamps) % 2 == 0, 1.0, -1.0)
    lamp_z = lamp_side * (HALF_STREET + 0.5)
    builder.add(g.instance(lamp, np.stack([lamp_x, np.full(lamps, 0.16), lamp_z], 1), 1.0,
                           g.yaw(np.where(lamp_side > 0, np.pi, 0.0))))

    cafe, cafes = g.fit(int(0.05 * budget), g.preferred(40, triangles, 2), props.table, range(6, 1024))
    cafe_positions = np.stack([rng.uniform(2, LENGTH - 2, cafes), np.full(cafes, 0.16),
                               np.where(rng.random(cafes) < 0.5, 1, -1) * rng.uniform(HALF_STREET + 1.0,
                                                                                    HALF_STREET + SIDEWALK - 1.0, cafes)], 1)
    builder.add(g.instance(cafe, cafe_positions))
    parasol, _ = g.fit(int(0.03 * budget), cafes, props.umbrella, range(6, 1024))
    builder.add(g.instance(parasol, cafe_positions))
    seat, seats = g.fit(int(0.05 * budget), 2 * cafes, props.chair, range(3, 256))
    angle = rng.uniform(0, 2 * np.pi, seats)
    seat_positions = cafe_positions[np.arange(seats) % cafes] + np.stack(
        [0.7 * np.cos(angle), np.zeros(seats), 0.7 * np.sin(angle)], 1)
    builder.add(g.instance(seat, seat_positions, 1.0, g.yaw(np.pi / 2 - angle)))

    tree_count = max(2, int(LENGTH / 16))
    tree_bases = np.stack([np.linspace(8, LENGTH - 8, tree_count), np.full(tree_count, 0.16),
                           np.where(np.arange(tree_count) % 2 == 0, 1, -1) * (HALF_STREET + SIDEWALK / 2)], 1)
    for part in props.trees(rng, tree_bases, rng.uniform(6.0, 9.0, tree_count), int(0.04 * budget),
                            int(0.14 * budget), leaf_size=0.15):
        builder.add(part)

    # Cobblestones fill the rest of the budget: many small boxes on the roadway.
    stones = max(1, g.remaining(triangles, builder) // 12)
    stone_positions = g.uniform(rng, stones, [0, 0.0, -HALF_STREET], [LENGTH, 0.02, HALF_STREET])
    stone_size = rng.uniform(0.08, 0.22, (stones, 1)) * [1.0, 0.4, 0.8]
    builder.add(g.instance(g.box(), stone_positions, stone_size, g.yaw(rng.uniform(-0.3, 0.3, stones))))
    return builder.build()
