"""Frames into files: captions drawn on a frame, and GIF (Pillow) or MP4 (ffmpeg) bytes.

GIF always works (Pillow is a dependency). Frames share one palette made from a sample of
them, without dithering, so consecutive frames differ only where something moved and
Pillow writes just that part; identical frames in a row become one longer frame. MP4
needs an ffmpeg binary: on the PATH, or the one the `imageio-ffmpeg` wheel ships.
"""

from __future__ import annotations

import functools
import io
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

CAPTION_BACKGROUND = (24, 24, 32)
CAPTION_TEXT = (255, 255, 255)
VIOLATION = (200, 20, 20)
BORDER = 4  # pixels of red round a frame with a violation
PALETTE_SAMPLES = 6  # frames the shared GIF palette is made from


class EncoderMissing(RuntimeError):
    """No MP4 encoder (ffmpeg) is installed."""

    @classmethod
    def for_mp4(cls) -> EncoderMissing:
        return cls(
            "no MP4 encoder: install ffmpeg (apt-get install ffmpeg, or pip install "
            "imageio-ffmpeg), or write a .gif"
        )


@functools.cache
def _font(size: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    return ImageFont.load_default(size=size)


def _wrap(draw: ImageDraw.ImageDraw, text: str, font, width: float) -> list[str]:
    """`text` in lines no wider than `width` (a word longer than that stands alone)."""
    lines: list[str] = []
    for word in text.split():
        if lines and draw.textlength(f"{lines[-1]} {word}", font=font) <= width:
            lines[-1] = f"{lines[-1]} {word}"
        else:
            lines.append(word)
    return lines or [""]


def caption(image: np.ndarray, text: str, violation: str | None = None) -> np.ndarray:
    """The frame with `text` in a bar along its bottom; with a violation, a red border and
    the violation in a red bar along its top (wrapped to the frame's width)."""
    height, width = image.shape[:2]
    size = max(9, height // 20)
    font, pad = _font(size), max(2, size // 3)
    picture = Image.fromarray(image)
    draw = ImageDraw.Draw(picture)
    bar = size + 2 * pad
    draw.rectangle((0, height - bar, width, height), fill=CAPTION_BACKGROUND)
    draw.text((pad + BORDER, height - bar + pad), text, font=font, fill=CAPTION_TEXT)
    if violation is not None:
        draw.rectangle((0, 0, width - 1, height - 1), outline=VIOLATION, width=BORDER)
        lines = _wrap(draw, f"INVALID: {violation}", font, width - 2 * (pad + BORDER))
        lines = lines[: max(1, (height // 2) // (size + pad))]
        top = len(lines) * (size + pad) + pad
        draw.rectangle((0, 0, width, top), fill=VIOLATION)
        for i, line in enumerate(lines):
            draw.text((pad + BORDER, pad + i * (size + pad)), line, font=font, fill=CAPTION_TEXT)
    return np.asarray(picture)


def _palette(frames: list[np.ndarray]) -> Image.Image:
    """One 256-colour palette for every frame: from a few frames spread over the replay
    and the overlay colours (so captions and violations keep their exact colours)."""
    picks = sorted(
        {round(i * (len(frames) - 1) / max(1, PALETTE_SAMPLES - 1)) for i in range(PALETTE_SAMPLES)}
    )
    swatch = np.zeros((4, frames[0].shape[1], 3), dtype=np.uint8)
    for row, colour in enumerate((CAPTION_BACKGROUND, CAPTION_TEXT, VIOLATION, (0, 0, 0))):
        swatch[row] = colour
    sample = np.concatenate([frames[i] for i in picks] + [swatch], axis=0)
    return Image.fromarray(sample).quantize(
        256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE
    )


def gif_bytes(frames: list[np.ndarray], fps: float) -> bytes:
    """An endlessly looping GIF showing each frame for 1/fps s."""
    if not frames:
        raise ValueError("no frames to write")
    palette = _palette(frames)
    images = [
        Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE) for f in frames
    ]
    out = io.BytesIO()
    images[0].save(
        out,
        format="GIF",
        save_all=True,
        append_images=images[1:],
        duration=round(1000 / fps),
        loop=0,
    )
    return out.getvalue()


def ffmpeg() -> str | None:
    """An ffmpeg binary: the PATH's, else the imageio-ffmpeg wheel's; None without one."""
    found = shutil.which("ffmpeg")
    if found:
        return found
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        return imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError:
        return None


def mp4_bytes(frames: list[np.ndarray], fps: float) -> bytes:
    """An H.264 MP4 of the frames at `fps` (EncoderMissing without ffmpeg)."""
    exe = ffmpeg()
    if exe is None:
        raise EncoderMissing.for_mp4()
    if not frames:
        raise ValueError("no frames to write")
    height, width = frames[0].shape[:2]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "replay.mp4"
        command = [
            exe, "-loglevel", "error", "-y",
            "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{width}x{height}", "-r", f"{fps:g}",
            "-i", "-",
            "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2",  # yuv420p wants even sides
            "-pix_fmt", "yuv420p", "-movflags", "+faststart",
            str(out),
        ]  # fmt: skip
        done = subprocess.run(
            command, input=b"".join(f.tobytes() for f in frames), capture_output=True, check=False
        )
        if done.returncode != 0:
            raise RuntimeError(f"ffmpeg failed: {done.stderr.decode(errors='replace')[-300:]}")
        return out.read_bytes()
