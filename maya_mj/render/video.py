"""Videos and stills written atomically: a half-written file never has the final name."""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np

from maya_mj.record.files import write_atomic


class VideoWriter:
    """Frames (BGR uint8) to an MP4 file; the file appears under its name only on close."""

    def __init__(self, path: str | os.PathLike, fps: float) -> None:
        self.path = Path(path)
        if self.path.suffix.lower() not in (".mp4", ".avi"):
            raise ValueError(f"video={str(path)!r}: the file must end in .mp4 or .avi")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.partial = self.path.with_name(f".{self.path.stem}.partial{self.path.suffix}")
        self.fps = fps
        self._writer: cv2.VideoWriter | None = None
        self.frames = 0

    def write(self, frame: np.ndarray) -> None:
        if self._writer is None:
            fourcc = cv2.VideoWriter_fourcc(
                *("mp4v" if self.path.suffix.lower() == ".mp4" else "MJPG")
            )
            height, width = frame.shape[:2]
            self._writer = cv2.VideoWriter(str(self.partial), fourcc, self.fps, (width, height))
            if not self._writer.isOpened():
                raise OSError(f"cannot write video {self.path}: OpenCV has no encoder for it")
        self._writer.write(np.ascontiguousarray(frame))
        self.frames += 1

    def close(self) -> None:
        if self._writer is not None:
            self._writer.release()
            os.replace(self.partial, self.path)
            self._writer = None

    def abort(self) -> None:
        if self._writer is not None:
            self._writer.release()
            self._writer = None
        self.partial.unlink(missing_ok=True)

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, exc_type, *exc) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def write_image(path: str | os.PathLike, image_bgr: np.ndarray) -> Path:
    """Encode in the format the suffix names, then write the file whole."""
    path = Path(path)
    ok, encoded = cv2.imencode(path.suffix or ".png", image_bgr)
    if not ok:
        raise OSError(f"cannot write image {path}: OpenCV cannot encode {path.suffix!r}")
    return write_atomic(path, encoded.tobytes())
