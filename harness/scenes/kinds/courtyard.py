"""A Mexican courtyard in the spirit of San Miguel: a tiled patio enclosed by two-storey
arcades of columns and arches, a fountain, café tables and chairs, potted plants and
trees (dense vegetation that overlaps the architecture)."""

import numpy as np

from harness.scenes import geometry as g
from harness.scenes import props

KIND = "courtyard"
VERSION = 1
DESCRIPTION = "patio with two-storey arcades, fountain, tables, potted plants, trees (san_miguel)"

SIZE = 30.0  # the patio spans x, z in [0, 30]
ARCADE = 4.0  # depth of the arcade walk around it
STOREY = 4.5
SPAN = 3.0  # column spacing


def _arch(segments: int) -> g.Template:
    """A semicircular arch of SPAN between two columns: voussoir boxes on a half circle,
    in the xy plane."""
    angle = np.linspace(0.0, np.pi, segments + 1)
    middle = (angle[:-1] + angle[1:]) / 2
    radius = SPAN / 2 - 0.2
    centers = np.stack([radius * np.cos(middle), radius * np.sin(middle), np.zeros(segments)], 1)
    size = [0.3, 2 * radius * np.sin(np.pi / (2 * segments)) + 0.02, 0.4]
    # Each voussoir is rotated so that its long side follows the circle.
    return g.MeshBuilder([g.instance(g.box(), centers, size, _roll(middle))]).template()


def _roll(angles: np.ndarray) -> np.ndarray:
    """Rotations about +Z, (n, 3, 3)."""
    c, s = np.cos(angles), np.sin(angles)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([c, -s, z, s, c, z, z, z, o], axis=-1).reshape(-1, 3, 3).astype(np.float32)


def _arcade_frames(along: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points at the given distances along the four sides of the patio, and the yaw that
    turns +x (the direction an arch spans) to run along that side."""
    zero, full = np.zeros_like(along), np.full_like(along, SIZE)
    sides = [
        (np.stack([along, zero, zero], 1), 0.0),
        (np.stack([along, zero, full], 1), 0.0),
        (np.stack([zero, zero, along], 1), -np.pi / 2),
        (np.stack([full, zero, along], 1), -np.pi / 2),
    ]
    return np.concatenate([b for b, _ in sides]), np.concatenate([np.full(len(b), a) for b, a in sides])


def _two_storeys(points: np.ndarray, yaws: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.concatenate([points, points + [0, STOREY, 0]]), np.concatenate([yaws, yaws])


def generate(triangles: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.Generator(np.random.PCG64(seed))
    builder = g.MeshBuilder()
    outer = SIZE + 2 * ARCADE
    builder.add(g.one(g.box(), [SIZE / 2, -0.1, SIZE / 2], [outer, 0.2, outer]))
    for floor in (1, 2):  # the gallery floor and the roof of the arcades, as four slabs each
        for center, size in [([SIZE / 2, 0, -ARCADE / 2], [outer, 0.3, ARCADE]),
                             ([SIZE / 2, 0, SIZE + ARCADE / 2], [outer, 0.3, ARCADE]),
                             ([-ARCADE / 2, 0, SIZE / 2], [ARCADE, 0.3, SIZE]),
                             ([SIZE + ARCADE / 2, 0, SIZE / 2], [ARCADE, 0.3, SIZE])]:
            builder.add(g.one(g.box(), np.add(center, [0, floor * STOREY, 0]), size))
    for center, size in [([SIZE / 2, STOREY, -ARCADE], [outer, 2 * STOREY, 0.4]),
                         ([SIZE / 2, STOREY, SIZE + ARCADE], [outer, 2 * STOREY, 0.4]),
                         ([-ARCADE, STOREY, SIZE / 2], [0.4, 2 * STOREY, outer]),
                         ([SIZE + ARCADE, STOREY, SIZE / 2], [0.4, 2 * STOREY, outer])]:
        builder.add(g.one(g.box(), center, size))  # back walls
    budget = g.remaining(triangles, builder)

    along = np.arange(0.0, SIZE + 0.01, SPAN)
    columns_at, _ = _two_storeys(*_arcade_frames(along))
    column, columns = g.fit(int(0.1 * budget), len(columns_at), g.cylinder, range(6, 2048))
    builder.add(g.instance(column, props.pick(rng, columns_at, columns), [0.22, STOREY - 1.2, 0.22]))
    # An arch springs from the top of a column to the next one along its side.
    spans_at, span_yaws = _two_storeys(*_arcade_frames(along[:-1]))
    span_direction = np.stack([np.cos(span_yaws), np.zeros_like(span_yaws), -np.sin(span_yaws)], 1)
    arch, arches = g.fit(int(0.1 * budget), len(spans_at), _arch, range(4, 4096))
    placed = np.resize(np.arange(len(spans_at)), arches)
    builder.add(g.instance(arch, spans_at[placed] + span_direction[placed] * SPAN / 2 + [0, STOREY - 1.2, 0], 1.0,
                           g.yaw(span_yaws[placed])))
    # Balusters of the gallery railing, spread along the upper spans.
    gallery = len(spans_at) // 2
    baluster, balusters = g.fit(int(0.05 * budget), g.preferred(2000, triangles, 20),
                                lambda s: g.cylinder(s, 0.6), range(4, 256))
    which = gallery + rng.integers(0, gallery, balusters)
    baluster_at = spans_at[which] + span_direction[which] * rng.uniform(0, SPAN, (balusters, 1)) + [0, 0.15, 0]
    builder.add(g.instance(baluster, baluster_at, [0.04, 0.9, 0.04]))

    tiles = max(1, int(0.12 * budget) // 12)
    tile_positions = g.uniform(rng, tiles, [0.0, 0.0, 0.0], [SIZE, 0.02, SIZE])
    builder.add(g.instance(g.box(), tile_positions, rng.uniform(0.25, 0.35, (tiles, 1)) * [1.0, 0.1, 1.0],
                           g.yaw(rng.integers(0, 4, tiles) * (np.pi / 2) + rng.uniform(-0.02, 0.02, tiles))))

    center = np.array([SIZE / 2, 0.0, SIZE / 2])
    basin, _ = g.fit(int(0.04 * budget), 2, g.torus, range(8, 1024))
    builder.add(g.instance(basin, np.array([center + [0, 0.5, 0], center + [0, 1.6, 0]]),
                           np.array([[2.0, 1.5, 2.0], [0.8, 0.8, 0.8]])))
    spout, _ = g.fit(int(0.02 * budget), 1, g.cylinder, range(8, 4096))
    builder.add(g.one(spout, center, [0.2, 2.2, 0.2]))

    table, tables = g.fit(int(0.06 * budget), g.preferred(40, triangles, 3), props.table, range(6, 2048))
    ring = rng.uniform(0, 2 * np.pi, tables)
    distance = rng.uniform(5.0, 12.0, tables)
    table_positions = center + np.stack([distance * np.cos(ring), np.zeros(tables), distance * np.sin(ring)], 1)
    builder.add(g.instance(table, table_positions))
    chair, chairs = g.fit(int(0.08 * budget), 3 * tables, props.chair, range(3, 512))
    angle = rng.uniform(0, 2 * np.pi, chairs)
    chair_positions = table_positions[np.arange(chairs) % tables] + np.stack(
        [0.75 * np.cos(angle), np.zeros(chairs), 0.75 * np.sin(angle)], 1)
    builder.add(g.instance(chair, chair_positions, 1.0, g.yaw(np.pi / 2 - angle)))

    pot, pots = g.fit(int(0.03 * budget), g.preferred(60, triangles, 4), lambda s: g.cylinder(s, 1.3), range(6, 1024))
    pot_positions = props.pick(rng, columns_at[: len(columns_at) // 2], pots) + rng.uniform(-0.8, 0.8, (pots, 3)) * [1, 0, 1]
    builder.add(g.instance(pot, pot_positions, [0.3, 0.6, 0.3]))
    builder.add(props.bushes(rng, pot_positions + [0, 1.1, 0], 0.6, int(0.1 * budget)))

    tree_count = 6
    tree_angle = np.linspace(0, 2 * np.pi, tree_count, endpoint=False) + rng.uniform(-0.2, 0.2, tree_count)
    tree_bases = center + np.stack([9.0 * np.cos(tree_angle), np.zeros(tree_count), 9.0 * np.sin(tree_angle)], 1)
    for part in props.trees(rng, tree_bases, rng.uniform(9.0, 13.0, tree_count), int(0.04 * budget),
                            g.remaining(triangles, builder) - int(0.04 * budget), leaf_size=0.12):
        builder.add(part)
    return builder.build()
