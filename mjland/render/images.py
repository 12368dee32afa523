"""Image primitives for videos and observations: depth colouring, panels, masks, resizing."""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

# Separator between panel tiles (pixels) and its colour.
PANEL_SEPARATOR_PX = 2
_PANEL_SEPARATOR_RGB = (255, 255, 255)
# Height of the label strip drawn above each tile (pixels) and its font size (points at 100 dpi).
LABEL_STRIP_PX = 16
_LABEL_FONT_PT = 8.5

# Inferno (matplotlib, CC0) sampled at 9 evenly spaced points; depth_to_rgb interpolates it.
_INFERNO_ANCHORS = np.array(
    [
        [0.001, 0.000, 0.014],
        [0.129, 0.047, 0.291],
        [0.342, 0.062, 0.429],
        [0.541, 0.135, 0.415],
        [0.736, 0.216, 0.330],
        [0.894, 0.353, 0.194],
        [0.978, 0.558, 0.035],
        [0.975, 0.798, 0.206],
        [0.988, 0.998, 0.645],
    ]
)


# A box in an image: (top, left, bottom, right) pixel indices, bottom and right exclusive.
Box = tuple[int, int, int, int]


@functools.cache
def _colormap_lut() -> np.ndarray:
    positions = np.linspace(0.0, 1.0, len(_INFERNO_ANCHORS))
    levels = np.linspace(0.0, 1.0, 256)
    lut = np.stack([np.interp(levels, positions, _INFERNO_ANCHORS[:, c]) for c in range(3)], -1)
    return np.round(lut * 255.0).astype(np.uint8)


def depth_to_rgb(depth: np.ndarray, near: float = 0.0, far: float | None = None) -> np.ndarray:
    """Returns a depth image in metres as uint8 (H, W, 3): near bright yellow, far black.

    The map is inferno (perceptually uniform, monotonic in lightness). Depths are clipped to
    [near, far]; non-finite pixels read as far. `far=None` uses the image's largest finite depth,
    which rescales every frame: pass a fixed `far` for videos.
    """
    depth = np.asarray(depth, dtype=np.float64)
    if depth.ndim != 2:
        raise ValueError(f"expected a (H, W) depth image, got shape {depth.shape}")
    finite = np.isfinite(depth)
    if far is None:
        far = float(depth[finite].max()) if finite.any() else near + 1.0
    if not far > near:
        raise ValueError(f"far ({far}) must exceed near ({near})")
    depth = np.where(finite, depth, far)
    closeness = 1.0 - (np.clip(depth, near, far) - near) / (far - near)
    return _colormap_lut()[np.round(closeness * 255.0).astype(np.intp)]


@functools.lru_cache(maxsize=64)
def _label_strip(label: str, width: int) -> np.ndarray:
    # Matplotlib's Agg canvas (no pyplot, no display) rasterizes the text; strips are cached
    # because a video labels every frame identically.
    dpi = 100
    figure = Figure(figsize=(width / dpi, LABEL_STRIP_PX / dpi), dpi=dpi, facecolor="black")
    figure.text(0.5, 0.5, label, color="white", fontsize=_LABEL_FONT_PT, ha="center", va="center")
    canvas = FigureCanvasAgg(figure)
    canvas.draw()
    strip = np.asarray(canvas.buffer_rgba())[:LABEL_STRIP_PX, :width, :3].copy()
    strip.flags.writeable = False
    return strip


def check_rgb_image(image: np.ndarray, what: str) -> np.ndarray:
    """Returns `image` as an array; ValueError naming `what` unless it is uint8 (H, W, 3)."""
    image = np.asarray(image)
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(
            f"{what} must be uint8 (H, W, 3), got {image.dtype} {image.shape}; "
            "convert depth with depth_to_rgb() first"
        )
    return image


def panel(frames: Sequence[np.ndarray], labels: Sequence[str] | None = None) -> np.ndarray:
    """Returns equally tall RGB images side by side, with a thin white separator between them.

    Args:
        frames: uint8 (H, W, 3) images of one height (convert depth with `depth_to_rgb`).
        labels: optional caption per frame, drawn in a 16-pixel strip above it.
    """
    if not frames:
        raise ValueError("panel needs at least one frame")
    images = [check_rgb_image(frame, f"frame {i}") for i, frame in enumerate(frames)]
    heights = {image.shape[0] for image in images}
    if len(heights) != 1:
        raise ValueError(f"panel frames must share one height, got {sorted(heights)}")
    if labels is not None:
        if len(labels) != len(images):
            raise ValueError(f"got {len(labels)} labels for {len(images)} frames")
        images = [
            np.concatenate([_label_strip(label, image.shape[1]), image], axis=0)
            for label, image in zip(labels, images, strict=True)
        ]
    separator = np.empty((images[0].shape[0], PANEL_SEPARATOR_PX, 3), np.uint8)
    separator[:] = _PANEL_SEPARATOR_RGB
    tiles = [images[0]]
    for image in images[1:]:
        tiles += [separator, image]
    return np.concatenate(tiles, axis=1)


def paint(image: np.ndarray, mask: np.ndarray, colour: Sequence[int]) -> np.ndarray:
    """Returns a copy of a uint8 (H, W, 3) image with the masked pixels set to `colour`."""
    image = np.array(check_rgb_image(image, "image"), copy=True)
    image[np.asarray(mask, bool)] = np.asarray(colour, np.uint8)
    return image


def box_outline(box: Box, height: int, width: int, line: int = 1) -> np.ndarray:
    """Returns a boolean (H, W) mask of a box's border, `line` pixels wide, inside the box."""
    top, left, bottom, right = box
    mask = np.zeros((height, width), bool)
    mask[top:bottom, left:right] = True
    mask[top + line : bottom - line, left + line : right - line] = False
    return mask


def resize_nearest(image: np.ndarray, height: int, width: int) -> np.ndarray:
    """Returns an image (H, W, ...) resampled to (height, width) by nearest neighbour.

    For showing small observations (84x84) beside video frames, pixels kept sharp.
    """
    image = np.asarray(image)
    rows = (np.arange(height) * image.shape[0] // height).clip(0, image.shape[0] - 1)
    columns = (np.arange(width) * image.shape[1] // width).clip(0, image.shape[1] - 1)
    return image[rows][:, columns]
