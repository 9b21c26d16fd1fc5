"""Streaming H.264 MP4 (yuv420p, faststart) through imageio-ffmpeg's bundled ffmpeg.

Frames go to ffmpeg one at a time, never all in memory. The file is written under a
temporary name and renamed when ffmpeg has finished it, so a file named video.mp4 is always
complete. OpenCV's mp4v writer is the fallback when imageio-ffmpeg is missing; it does not
play in browsers, and the writer says so.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from apfcc2d.render.frame import FrameDrawer
from apfcc2d.runfiles.outputs import commit


class VideoWriter:
    def __init__(self, path: str | Path, width: int, height: int, fps: int) -> None:
        self.path = Path(path)
        self.tmp = self.path.with_name(f".{self.path.stem}.part{self.path.suffix}")
        self.size = (width, height)
        self.frames = 0
        self.codec = "h264"
        try:
            import imageio_ffmpeg
        except ImportError:  # pragma: no cover - exercised only without the dependency
            import cv2

            print("apfcc2d: imageio-ffmpeg is not installed: writing MPEG-4 part 2 (mp4v), "
                  "which browsers do not play", file=sys.stderr)
            self.codec = "mp4v"
            self._cv = cv2.VideoWriter(str(self.tmp), cv2.VideoWriter_fourcc(*"mp4v"), fps,
                                       self.size)
            self._gen = None
            return
        self._cv = None
        self._gen = imageio_ffmpeg.write_frames(
            str(self.tmp), self.size, pix_fmt_in="bgr24", pix_fmt_out="yuv420p", fps=fps,
            codec="libx264", macro_block_size=2, ffmpeg_log_level="error",
            output_params=["-preset", "veryfast", "-crf", "23", "-movflags", "+faststart",
                           "-f", "mp4"],
        )
        self._gen.send(None)

    def write(self, frame: np.ndarray, repeat: int = 1) -> None:
        data = np.ascontiguousarray(frame)
        for _ in range(repeat):
            if self._gen is not None:
                self._gen.send(data)
            else:
                self._cv.write(data)
            self.frames += 1

    def discard(self) -> None:
        """Stop, and leave no file (an earlier one under the final name stays)."""
        self.frames = 0
        self.close()

    def close(self) -> None:
        """Finish the file and move it to its final name (nothing if no frame was written)."""
        if self._gen is not None:
            self._gen.close()
            self._gen = None
        elif self._cv is not None:
            self._cv.release()
            self._cv = None
        if self.frames and self.tmp.exists():
            commit(self.tmp, self.path)
        elif self.tmp.exists():
            self.tmp.unlink()


class RunVideo:
    """Turns recorded steps into frames at ``fps``: frame k shows the state at sim time
    k * speed / fps (the latest recorded state at or before it), with fading trails."""

    def __init__(self, path: Path, world, label: str = "", bodies=None) -> None:
        r = world.render
        w, h = r.width + r.width % 2, r.height + r.height % 2  # yuv420p needs even sizes
        self.drawer = FrameDrawer(world, w, h, label, bodies)
        self.writer = VideoWriter(path, w, h, r.fps)
        self.fps = r.fps
        self.interval = r.speed / r.fps
        self.next_k = 0
        self.show_cones, self.show_forces = r.show_cones, r.show_forces
        self.show_sensing = r.show_sensing
        n = len(world.agents)
        self.trails = r.trails
        self.L = max(2, int(np.ceil(r.trail_seconds / self.interval)))
        self.ring = np.zeros((self.L, n, 2))
        self.filled = 0

    def due(self, t: float) -> int:
        """How many frames fall due at sim time t."""
        k_last = int(np.floor(t / self.interval + 1e-9))
        return max(0, k_last - self.next_k + 1)

    def add(self, state) -> None:
        count = self.due(state.t)
        if count == 0:
            return
        n = self.drawer.n
        self.ring[self.filled % self.L] = state.pos[:n]
        self.filled += 1
        trail = None
        if self.trails:
            if self.filled <= self.L:
                trail = self.ring[: self.filled]
            else:
                trail = np.roll(self.ring, -(self.filled % self.L), axis=0)
        img = self.drawer.draw(state, trail, self.show_cones, self.show_forces,
                               self.show_sensing)
        self.writer.write(img, count)
        self.next_k += count

    def close(self) -> dict:
        self.writer.close()
        return {"file": self.writer.path.name, "frames": self.writer.frames, "fps": self.fps,
                "codec": self.writer.codec, "width": self.drawer.w, "height": self.drawer.h}


def expected_frames(t_end: float, fps: int, speed: float) -> int:
    """Frames a run's video holds: one per 1/fps of video time, the first at t = 0."""
    return int(math.floor(t_end * fps / speed + 1e-9)) + 1
