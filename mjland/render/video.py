"""Video and still files: H.264 MP4 through imageio-ffmpeg, looping GIF, PNG; all written
atomically."""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

import imageio.v2 as imageio
import imageio.v3 as iio
import numpy as np

from mjland.render.images import check_rgb_image
from mjland.sim.files import atomic_path


def _even(frame: np.ndarray) -> np.ndarray:
    # yuv420p subsamples chroma 2x2, so H.264 needs even sizes: repeat the last row/column.
    pad_rows, pad_cols = frame.shape[0] % 2, frame.shape[1] % 2
    if pad_rows or pad_cols:
        frame = np.pad(frame, ((0, pad_rows), (0, pad_cols), (0, 0)), mode="edge")
    return frame


def write_video(path: str | os.PathLike[str], frames: Iterable[np.ndarray], fps: float) -> Path:
    """Writes uint8 (H, W, 3) frames as an H.264 (yuv420p) MP4, or a looping GIF when `path`
    ends in .gif, and returns its path.

    MP4 frames are streamed, so `frames` may be a generator. All frames must share one size; an
    odd height or width is padded by one repeated pixel row/column, since yuv420p needs even
    sizes. Parent folders are created. The video is written to a temporary file beside `path`
    and renamed at the end, so a crash never leaves a truncated file at `path`.
    """
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    target = Path(path)
    if target.suffix.lower() == ".gif":
        return _write_gif(target, frames, fps)
    with atomic_path(target) as temporary:
        writer = None
        try:
            first_shape = None
            for i, frame in enumerate(frames):
                frame = check_rgb_image(frame, f"video frame {i}")
                if first_shape is None:
                    first_shape = frame.shape
                    writer = imageio.get_writer(
                        temporary,
                        format="FFMPEG",
                        mode="I",
                        fps=fps,
                        codec="libx264",
                        pixelformat="yuv420p",
                        # Sizes are made even here; imageio would otherwise resize to 16-multiples.
                        macro_block_size=1,
                        ffmpeg_log_level="error",
                    )
                elif frame.shape != first_shape:
                    raise ValueError(
                        f"video frame {i} has shape {frame.shape}, frame 0 had {first_shape}"
                    )
                writer.append_data(_even(frame))
            if writer is None:
                raise ValueError(f"no frames to write to {target}")
        finally:
            if writer is not None:
                writer.close()
    return target


def _write_gif(target: Path, frames: Iterable[np.ndarray], fps: float) -> Path:
    """Writes frames as a GIF that loops for ever (Pillow through imageio), atomically."""
    checked = []
    for i, frame in enumerate(frames):
        frame = check_rgb_image(frame, f"video frame {i}")
        if checked and frame.shape != checked[0].shape:
            first = checked[0].shape
            raise ValueError(f"video frame {i} has shape {frame.shape}, frame 0 had {first}")
        checked.append(frame)
    if not checked:
        raise ValueError(f"no frames to write to {target}")
    with atomic_path(target) as temporary:
        iio.imwrite(temporary, np.stack(checked), extension=".gif", duration=1000.0 / fps, loop=0)
    return target


def write_png(path: str | os.PathLike[str], image: np.ndarray) -> Path:
    """Writes a uint8 (H, W, 3) image as PNG (atomically, like `write_video`); returns its path."""
    image = check_rgb_image(image, "image")
    target = Path(path)
    with atomic_path(target) as temporary:
        iio.imwrite(temporary, image, extension=".png")
    return target
