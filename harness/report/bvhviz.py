"""A picture of a BVH per scene: the boxes of one tree level over the mesh, rendered
off-screen with pyvista (set up as harness.scenes.preview does).

The core outputs no boxes, so the tree drawn is illustrative: the top levels of a
median split on triangle centroids, not the core's PLOC++ tree."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

from harness.scenes.ply import read_ply
from harness.scenes.preview import aim_camera, triangle_mesh, save_and_close, pyvista

LEVEL = 3  # 8 boxes: enough to see the split, few enough to tell apart
CAPTION = (f"illustrative top levels: the {2 ** LEVEL} boxes of level {LEVEL} of a median split on triangle centroids; "
           "one picture per scene for every method, as the CWBVH method's tree is the 8-wide one with its children "
           "put in octant slots")


def level_boxes(vertices: np.ndarray, faces: np.ndarray, level: int = LEVEL) -> list[tuple[np.ndarray, np.ndarray]]:
    """The bounds (low, high) of the nodes at the given depth of a binary tree that halves
    the triangles at the median centroid along the longest axis of their centroids."""
    triangles = vertices[faces]
    centroids = triangles.mean(axis=1)
    nodes = [np.arange(len(faces))]
    for _ in range(level):
        children = []
        for node in nodes:
            if len(node) < 2:
                children.append(node)
                continue
            axis = int(np.argmax(np.ptp(centroids[node], axis=0)))
            order = node[np.argsort(centroids[node, axis], kind="stable")]
            children += [order[: len(order) // 2], order[len(order) // 2:]]
        nodes = children
    return [(triangles[node].reshape(-1, 3).min(axis=0), triangles[node].reshape(-1, 3).max(axis=0))
            for node in nodes]


def bvh_picture(scene: Path, png: Path, size: tuple[int, int] = (900, 600)) -> Path:
    """Renders the scene, half transparent to show the boxes inside, with the level boxes
    as coloured wireframes, seen from above a corner (scenes are y-up)."""
    vertices, faces = read_ply(scene)
    plotter = pyvista.Plotter(off_screen=True, window_size=list(size))
    plotter.add_mesh(triangle_mesh(vertices, faces), color="tan", opacity=0.45)
    colors = matplotlib.colormaps["tab10"].colors
    for index, (low, high) in enumerate(level_boxes(vertices, faces)):
        box = pyvista.Box(bounds=(low[0], high[0], low[1], high[1], low[2], high[2]))
        plotter.add_mesh(box, style="wireframe", color=colors[index % len(colors)], line_width=3)
    low, high = vertices.min(axis=0), vertices.max(axis=0)
    center, diagonal = (low + high) / 2, float(np.linalg.norm(high - low))
    aim_camera(plotter, center + np.array([0.5, 0.6, 0.75]) * diagonal, center, (0.0, 1.0, 0.0), 40.0)
    png.parent.mkdir(parents=True, exist_ok=True)
    return save_and_close(plotter, png)
