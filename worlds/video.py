"""Writing an animation's frames as a video file, for every world kind's animation.

``.gif`` through Pillow (each frame quantised to 64 colours), ``.mp4`` (H.264, yuv420p)
through the ffmpeg binary that imageio-ffmpeg ships: no system ffmpeg, no display.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np

__all__ = ["VIDEO_SUFFIXES", "write_video"]

#: The file types :func:`write_video` writes.
VIDEO_SUFFIXES = (".gif", ".mp4")


def write_video(path: Path, images: Iterable[np.ndarray], size: tuple[int, int],
                fps: float) -> Path:
    """Write ``images`` (each (height, width, 3) uint8 RGB, ``size`` = (width, height)
    [px]) at ``fps`` frames per second to ``path`` (``.gif`` or ``.mp4``)."""
    if path.suffix not in VIDEO_SUFFIXES:
        raise ValueError(f"{path}: write one of {VIDEO_SUFFIXES}")
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix == ".gif":
        from PIL import Image

        # Octree keeps small areas of a distinct colour (the goal), which median cut merges.
        pics = [Image.fromarray(im).quantize(colors=64, method=Image.Quantize.FASTOCTREE)
                for im in images]
        pics[0].save(path, save_all=True, append_images=pics[1:], loop=0,
                     duration=round(1000 / fps))
        return path
    import imageio_ffmpeg

    writer = imageio_ffmpeg.write_frames(str(path), size, fps=fps, codec="libx264",
                                         pix_fmt_out="yuv420p", macro_block_size=1,
                                         ffmpeg_log_level="error",
                                         # ffmpeg shares the cores with the renderer:
                                         # its faster preset, a slightly larger file.
                                         output_params=["-preset", "veryfast"])
    writer.send(None)  # start ffmpeg
    try:
        for im in images:
            writer.send(np.ascontiguousarray(im))
    finally:
        writer.close()
    return path
