"""MP4 files from RGB frames, and which frames a run's samples owe the video.

:class:`VideoWriter` pipes raw RGB frames to the ffmpeg binary that ``imageio-ffmpeg`` ships
(H.264, yuv420p: what browsers and players read; :data:`ENCODER_OPTIONS`). :class:`FrameClock`
says how many frames are due at each sample time: frame k shows time t_k = k / fps [s] and is
taken from the first sample at or after t_k, for t_k < ``end_s``; so a run of ``end_s``
seconds with a sample at t = 0 gives ``round(end_s * fps)`` frames, whatever the sample
period (samples farther apart than a frame repeat the picture). The arithmetic is on integer
nanoseconds.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from closedloop_walking.core.errors import InvalidInputError

NS_PER_S = 1_000_000_000
ENCODER_OPTIONS = ("-preset", "veryfast", "-threads", "1")
"""x264's ``veryfast`` preset on one thread: 11-13 ms of CPU per 640x480 frame here against
22-23 ms for its default ``medium`` (files ~20 % larger; ``ultrafast``: 5.5 ms, 3.6x larger).
The encoder is a separate process; on a shared machine its CPU slows the run as rendering
does."""


class FrameClock:
    """Frames of a video of ``fps`` frames per second over [0, ``end_s``) (module docstring)."""

    def __init__(self, fps: int, end_s: float) -> None:
        if not isinstance(fps, int) or fps <= 0:
            raise InvalidInputError(f"video fps = {fps!r}: a positive whole number is needed")
        if not end_s > 0.0:
            raise InvalidInputError(f"video end_s = {end_s!r} s: must be > 0")
        self.fps = fps
        self.total = round(end_s * fps)
        """Frames of the whole video [-]."""
        self.next_frame = 0

    def due(self, t_ns: int) -> int:
        """How many frames the sample at ``t_ns`` [ns] shows (0 when none is due); counts
        them as shown."""
        shown_up_to = min(t_ns * self.fps // NS_PER_S + 1, self.total)  # frames with t_k <= t
        count = max(shown_up_to - self.next_frame, 0)
        self.next_frame += count
        return count


class VideoWriter:
    """Writes ``width`` x ``height`` RGB frames to ``path`` (an ``.mp4``) at ``fps``."""

    def __init__(self, path: str | os.PathLike, width: int, height: int, fps: int) -> None:
        import imageio_ffmpeg

        self.path = Path(path)
        if self.path.suffix.lower() != ".mp4":
            raise InvalidInputError(f"video {self.path}: the file name must end in .mp4")
        if width % 16 or height % 16:
            raise InvalidInputError(f"video {width}x{height}: width and height must be "
                                    "multiples of 16 (H.264 macroblocks)")  # fmt: skip
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.size = (width, height)
        self.frames = 0
        self._pipe = imageio_ffmpeg.write_frames(
            str(self.path), self.size, fps=fps, codec="libx264", pix_fmt_out="yuv420p",
            quality=7, macro_block_size=16, ffmpeg_log_level="error",
            output_params=list(ENCODER_OPTIONS),
        )  # fmt: skip
        self._pipe.send(None)

    def add(self, rgb: np.ndarray, repeat: int = 1) -> None:
        """Append ``rgb`` ((height, width, 3) uint8) ``repeat`` times."""
        width, height = self.size
        if rgb.shape != (height, width, 3) or rgb.dtype != np.uint8:
            raise InvalidInputError(f"video frame {rgb.shape} {rgb.dtype}: expected "
                                    f"({height}, {width}, 3) uint8")  # fmt: skip
        data = np.ascontiguousarray(rgb).tobytes()
        for _ in range(repeat):
            self._pipe.send(data)
        self.frames += repeat

    def close(self) -> Path:
        """Finish the file (ffmpeg writes its index) and return its path."""
        if self._pipe is not None:
            self._pipe.close()
            self._pipe = None
        return self.path


def read_video(path: str | os.PathLike) -> tuple[np.ndarray, float]:
    """Every frame of an MP4 ((frames, height, width, 3) uint8) and its frame rate [1/s],
    decoded by imageio-ffmpeg's ffmpeg."""
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path))
    meta = reader.__next__()
    width, height = meta["size"]
    frames = [np.frombuffer(raw, dtype=np.uint8).reshape(height, width, 3) for raw in reader]
    return np.stack(frames) if frames else np.zeros((0, height, width, 3), np.uint8), meta["fps"]
