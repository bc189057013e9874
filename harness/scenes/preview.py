"""Off-screen previews of a scene and its views (PNG), for people to check what the
benchmark traces. Rendering needs no display: VTK's OSMesa window (libosmesa6) is the
default; set VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow to render with EGL instead."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from harness.scenes.ply import read_ply
from harness.scenes.views import read_views

# Read by VTK when it creates a render window; without it VTK first tries X11 and warns.
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkOSOpenGLRenderWindow")

import pyvista  # noqa: E402  (must see the window choice above)

pyvista.OFF_SCREEN = True


def render_previews(scene: Path, views: Path | None, out_dir: Path, size: tuple[int, int] = (960, 540)) -> list[Path]:
    """Renders an overview of the scene from above (cameras as red markers looking at
    yellow targets) and the image of each view; returns the PNG paths."""
    vertices, faces = read_ply(scene)
    mesh = triangle_mesh(vertices, faces)
    camera_views = read_views(views) if views else []
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []

    low, high = vertices.min(0), vertices.max(0)
    center, diagonal = (low + high) / 2, float(np.linalg.norm(high - low))
    # Cut away what lies wholly in the top quarter (ceilings, roofs, crowns) to see inside.
    cut = low[1] + 0.75 * (high[1] - low[1])
    below = vertices[faces][:, :, 1].min(axis=1) <= cut
    overview = _plotter(triangle_mesh(vertices, faces[below]), size)
    for view in camera_views:
        position, target = np.array(view["position"]), np.array(view["look_at"])
        overview.add_mesh(pyvista.Sphere(radius=0.01 * diagonal, center=position), color="red")
        overview.add_mesh(pyvista.Line(position, target), color="red", line_width=2)
        overview.add_mesh(pyvista.Sphere(radius=0.006 * diagonal, center=target), color="yellow")
    aim_camera(overview, center + np.array([0.55, 0.6, 0.75]) * diagonal, center, (0.0, 1.0, 0.0), 45.0)
    written.append(save_and_close(overview, out_dir / "overview.png"))

    for view in camera_views:
        plotter = _plotter(mesh, size)
        aim_camera(plotter, view["position"], view["look_at"], view["up"], view["fov_y_deg"])
        written.append(save_and_close(plotter, out_dir / f"{view['name']}.png"))
    return written


# The pieces below are shared with the report's BVH pictures (harness.report.bvhviz).
def triangle_mesh(vertices: np.ndarray, faces: np.ndarray):
    """A pyvista mesh of triangles (faces: (n, 3) vertex indices)."""
    return pyvista.PolyData(vertices, np.hstack([np.full((len(faces), 1), 3, dtype=np.int32), faces]).ravel())


def _plotter(mesh, size: tuple[int, int]):
    plotter = pyvista.Plotter(off_screen=True, window_size=list(size))
    plotter.add_mesh(mesh, color="tan")
    return plotter


def aim_camera(plotter, position, look_at, up, fov_y_deg: float) -> None:
    """A pinhole camera as the core's views define it."""
    plotter.camera.position = tuple(position)
    plotter.camera.focal_point = tuple(look_at)
    plotter.camera.up = tuple(up)
    plotter.camera.view_angle = fov_y_deg
    plotter.reset_camera_clipping_range()


def save_and_close(plotter, path: Path) -> Path:
    """Writes the plotter's image to `path` (PNG) and releases its window."""
    plotter.screenshot(str(path))
    plotter.close()
    return path
