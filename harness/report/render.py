"""The paper's Figure 4: one render per scene, tone-mapped to PNG for the PDF with the
linear EXR kept: the sweep's untimed many-sample render of the scene (pictures.json) where
there is one, else the image of a timed run (results column `image_path`).

The sweep's renders are denoised with Intel Open Image Denoise (pyoidn), the noisy image
tone-mapped beside the denoised one (SCENE.noisy.png). Tone mapping: an exposure that puts the image's log-average luminance at middle grey
(KEY), so that rooms lit through windows read as well as open scenes, then extended
Reinhard with the white point at a high percentile, sRGB-encoded."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pandas as pd
import pyoidn

from harness.core_output import IMAGE_PATH
from harness.results_query import resolve, scene_order

WHITE_PERCENTILE = 99.5  # this radiance and above shows white; a few hot pixels do not darken the rest
KEY = 0.18  # the log-average luminance's place after exposure (Reinhard et al. 2002)
LUMINANCE = np.array([0.2126, 0.7152, 0.0722], dtype=np.float32)


def render_caption(separate: bool) -> str:
    where = ("the sweep's own render of the first view with many samples per pixel, untimed (pictures: in the "
             "config; a 4-ary BVH's), denoised with Intel Open Image Denoise (the noisy render is kept beside it as "
             "SCENE.noisy.png)" if separate else
             "the image of a timed run (a 4-ary BVH's where there is one; few samples, so noisy)")
    return (f"One render per scene: {where}. Tone-mapped from the core's linear PFM: exposure puts the log-average "
            f"luminance at {KEY} (rooms lit through windows read as well as open scenes), extended Reinhard with "
            f"white at the {WHITE_PERCENTILE}th percentile, sRGB; the linear EXR is kept beside the PNG.")


def scene_renders(frame: pd.DataFrame, out_dir: Path, pictures: dict[str, Path] | None = None
                  ) -> dict[str, Path | None]:
    """scene -> its tone-mapped PNG, None where neither the sweep's pictures nor a run of
    the scene left an image. The paper shows 4-ary renders: of the runs' images a 4-ary
    run's is preferred, then the first view."""
    pictures = pictures or {}
    renders = {}
    for scene in scene_order(frame):
        if scene in pictures:
            renders[scene] = tone_map(pictures[scene], out_dir / scene, denoise=True)
            continue
        if IMAGE_PATH not in frame:
            renders[scene] = None
            continue
        rows = frame[frame["scene"] == scene]
        rows = rows.assign(preference=rows["arity"] != 4).sort_values(["preference", "view"], kind="stable")
        found = next((path for path in map(resolve, rows[IMAGE_PATH]) if path is not None), None)
        renders[scene] = None if found is None else tone_map(found, out_dir / scene)
    return renders


def tone_map(image: Path, out_stem: Path, denoise: bool = False) -> Path:
    """Writes OUT_STEM.exr (the linear image, denoised where asked) and OUT_STEM.png
    (exposed to KEY, extended Reinhard with the white point at a high percentile,
    sRGB-encoded), and for a denoised image OUT_STEM.noisy.png; returns the PNG."""
    source = oiio.ImageBuf(str(image))
    if source.has_error:
        raise ValueError(f"{image}: {source.geterror()}")
    linear = np.ascontiguousarray(source.get_pixels(oiio.FLOAT)[..., :3], dtype=np.float32)
    out_stem.parent.mkdir(parents=True, exist_ok=True)
    if denoise:
        _write_png(linear, out_stem.with_name(f"{out_stem.name}.noisy.png"))
        linear = pyoidn.denoise(linear, hdr=True)
    _write(linear, out_stem.with_suffix(".exr"), oiio.HALF)
    return _write_png(linear, out_stem.with_suffix(".png"))


def _write_png(linear: np.ndarray, png: Path) -> Path:
    """The linear image exposed, tone-mapped and sRGB-encoded as an 8-bit PNG."""
    luminance = linear @ LUMINANCE
    log_average = float(np.exp(np.mean(np.log(np.maximum(luminance, 0) + 1e-4))))
    exposed = linear * (KEY / max(log_average, 1e-6))
    white = max(float(np.percentile(exposed @ LUMINANCE, WHITE_PERCENTILE)), 1e-6)
    mapped = np.clip(exposed * (1 + exposed / white**2) / (1 + exposed), 0, 1)  # white maps to 1
    encoded = np.where(mapped <= 0.0031308, 12.92 * mapped, 1.055 * mapped ** (1 / 2.4) - 0.055)
    _write(encoded.astype(np.float32), png, oiio.UINT8)
    return png


def _write(pixels: np.ndarray, path: Path, pixel_format) -> None:
    height, width, channels = pixels.shape
    buffer = oiio.ImageBuf(oiio.ImageSpec(width, height, channels, oiio.FLOAT))
    buffer.set_pixels(oiio.ROI(0, width, 0, height), np.ascontiguousarray(pixels))
    if not buffer.write(str(path), pixel_format):
        raise OSError(f"{path}: {buffer.geterror()}")
