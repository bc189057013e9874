"""The paper's Figure 4: one render per scene, from the PFM images the core wrote
(results column `image_path`), tone-mapped to PNG for the PDF with the linear EXR kept."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pandas as pd

from harness.core_output import IMAGE_PATH
from harness.results_query import resolve, scene_order

WHITE_PERCENTILE = 99.5  # this radiance and above shows white; a few hot pixels do not darken the rest


def scene_renders(frame: pd.DataFrame, out_dir: Path) -> dict[str, Path | None]:
    """scene -> its tone-mapped PNG, None where no run of the scene left an image. The
    paper shows 4-ary renders: a 4-ary run's image is preferred, then the first view."""
    if IMAGE_PATH not in frame:
        return {scene: None for scene in scene_order(frame)}
    renders = {}
    for scene in scene_order(frame):
        rows = frame[frame["scene"] == scene]
        rows = rows.assign(preference=rows["arity"] != 4).sort_values(["preference", "view"], kind="stable")
        found = next((path for path in map(resolve, rows[IMAGE_PATH]) if path is not None), None)
        renders[scene] = None if found is None else tone_map(found, out_dir / scene)
    return renders


def tone_map(image: Path, out_stem: Path) -> Path:
    """Writes OUT_STEM.exr (the linear image) and OUT_STEM.png (extended Reinhard with the
    white point at a high percentile, sRGB-encoded); returns the PNG."""
    source = oiio.ImageBuf(str(image))
    if source.has_error:
        raise ValueError(f"{image}: {source.geterror()}")
    linear = source.get_pixels(oiio.FLOAT)[..., :3]
    out_stem.parent.mkdir(parents=True, exist_ok=True)
    _write(linear, out_stem.with_suffix(".exr"), oiio.HALF)
    luminance = linear @ np.array([0.2126, 0.7152, 0.0722], dtype=np.float32)
    white = max(float(np.percentile(luminance, WHITE_PERCENTILE)), 1e-6)
    mapped = np.clip(linear * (1 + linear / white**2) / (1 + linear), 0, 1)  # white maps to 1
    encoded = np.where(mapped <= 0.0031308, 12.92 * mapped, 1.055 * mapped ** (1 / 2.4) - 0.055)
    png = out_stem.with_suffix(".png")
    _write(encoded.astype(np.float32), png, oiio.UINT8)
    return png


def _write(pixels: np.ndarray, path: Path, pixel_format) -> None:
    height, width, channels = pixels.shape
    buffer = oiio.ImageBuf(oiio.ImageSpec(width, height, channels, oiio.FLOAT))
    buffer.set_pixels(oiio.ROI(0, width, 0, height), np.ascontiguousarray(pixels))
    if not buffer.write(str(path), pixel_format):
        raise OSError(f"{path}: {buffer.geterror()}")
