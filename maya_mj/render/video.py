"""Videos and stills written atomically: a half-written file never has the final name.

Videos go through PyAV (FFmpeg's libraries; its wheels bundle libx264): an ``.mp4`` is
H.264 in 4:2:0 (``yuv420p``) with the index at the front (``faststart``), which is what
browsers play, where OpenCV's ``mp4v`` (MPEG-4 Part 2) they do not. An ``.avi`` is Motion
JPEG, every frame a still, for tools that step through a video frame by frame. Both use
the same library so that one install gives both; stills stay with OpenCV.
"""

from __future__ import annotations

import contextlib
import os
from fractions import Fraction
from pathlib import Path
from types import TracebackType
from typing import Any

import cv2
import numpy as np

from maya_mj.record.files import write_atomic

# Container format, then the encoders to try in order, and their pixel format. libx264 is in
# PyAV's wheels; libopenh264 is the H.264 encoder its later wheels carry as well, should a
# build leave x264 out.
_FORMATS: dict[str, tuple[str, tuple[str, ...], str]] = {
    ".mp4": ("mp4", ("libx264", "libopenh264"), "yuv420p"),
    ".avi": ("avi", ("mjpeg",), "yuvj420p"),
}
# x264's default preset (medium) took 42 ms a 960×540 frame on 2 cores, 25 s for a minute
# of video at 10 Hz; veryfast took 14 ms (mp4v 9) for a file no larger (88 kB against 117).
_ENCODER_OPTIONS = {"libx264": {"preset": "veryfast"}}


def _encoder(names: tuple[str, ...]) -> str:
    """The first of ``names`` that this FFmpeg build can encode with."""
    import av

    for name in names:
        try:
            av.codec.Codec(name, "w")
        except ValueError:  # av's UnknownCodecError
            continue
        return name
    raise OSError(f"PyAV's FFmpeg has none of the encoders {', '.join(names)}")


class VideoWriter:
    """Frames (BGR uint8, all of one size) to an ``.mp4`` (H.264) or ``.avi`` (MJPEG).

    The frames go to a hidden ``.NAME.partial.EXT`` beside the target, renamed to the target
    only by :meth:`close`: a run that fails or is interrupted (:meth:`abort`, or leaving a
    ``with`` block by an exception) leaves no file that looks like a finished video. A frame
    of odd width or height is padded by one row or column of its edge to even, as 4:2:0
    needs; :attr:`size` is the padded ``(width, height)``.
    """

    def __init__(self, path: str | os.PathLike, fps: float) -> None:
        self.path = Path(path)
        suffix = self.path.suffix.lower()
        if suffix not in _FORMATS:
            raise ValueError(f"video={str(path)!r}: the file must end in .mp4 or .avi")
        if not fps > 0:
            raise ValueError(f"video={str(path)!r}: fps={fps} must be positive")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.partial = self.path.with_name(f".{self.path.stem}.partial{self.path.suffix}")
        self.fps = fps
        self._format = _FORMATS[suffix]
        self._container: Any = None  # av's OutputContainer, opened at the first frame
        self._stream: Any = None
        self.size: tuple[int, int] | None = None
        self.frames = 0

    def _open(self, width: int, height: int) -> None:
        import av

        container_format, encoders, pixel_format = self._format
        codec = _encoder(encoders)
        options = {"movflags": "+faststart"} if container_format == "mp4" else {}
        self._container = av.open(str(self.partial), "w", format=container_format, options=options)
        try:
            rate = Fraction(self.fps).limit_denominator(1001)
            stream = self._container.add_stream(
                codec, rate=rate, options=_ENCODER_OPTIONS.get(codec, {})
            )
            stream.width, stream.height, stream.pix_fmt = width, height, pixel_format
            stream.codec_context.time_base = 1 / rate
            self._stream = stream
        except BaseException:
            self.abort()
            raise
        self.size = (width, height)

    def write(self, frame: np.ndarray) -> None:
        """Encode one BGR frame; the first one sets the video's size."""
        import av

        if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
            raise ValueError(f"a video frame is H×W×3 uint8 (BGR), not {frame.shape} {frame.dtype}")
        height, width = frame.shape[:2]
        even = (width + width % 2, height + height % 2)
        if self._container is None:
            self._open(*even)
        elif even != self.size:
            raise ValueError(
                f"frame of {width}×{height} in a video of {self.size[0]}×{self.size[1]}"
            )
        if (width, height) != even:  # 4:2:0 halves both axes: repeat the last row/column
            frame = np.pad(frame, ((0, height % 2), (0, width % 2), (0, 0)), mode="edge")
        picture = av.VideoFrame.from_ndarray(np.ascontiguousarray(frame), format="bgr24")
        picture.pts = self.frames
        self._container.mux(self._stream.encode(picture))
        self.frames += 1

    def close(self) -> None:
        """Flush the encoder and give the file its name; on a failure here, remove it."""
        if self._container is None:
            return
        try:
            self._container.mux(self._stream.encode(None))
            self._container.close()
        except BaseException:
            self.abort()
            raise
        self._container = self._stream = None
        os.replace(self.partial, self.path)

    def abort(self) -> None:
        """Drop the partial file; the target, if an earlier run wrote one, is left as it was."""
        if self._container is not None:
            container, self._container, self._stream = self._container, None, None
            with contextlib.suppress(Exception):  # a file being thrown away may be broken
                container.close()
        self.partial.unlink(missing_ok=True)

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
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
