"""Camera helpers of the Spot backend: decoding Spot image-service replies, and a RealSense camera.

`pyrealsense2` is an optional extra (`pip install decision-nav[realsense]`); it is imported only
when a `RealSenseCamera` is opened, with a clear message if it is missing.
"""

from __future__ import annotations

import io
import logging
import threading
import time

import numpy as np

from supervisor.errors import BackendError

log = logging.getLogger(__name__)


def decode_spot_image(image) -> np.ndarray:
    """A (H, W, 3) uint8 RGB array from a `bosdyn.api.Image` (raw RGB/RGBA/greyscale, or JPEG).

    Raises ValueError for depth images or malformed data.
    """
    from bosdyn.api import image_pb2

    Img = image_pb2.Image
    if image.format == Img.FORMAT_JPEG:
        try:
            from PIL import Image as PILImage
        except ImportError as err:  # pragma: no cover - Pillow comes with matplotlib
            raise ValueError("decoding JPEG images needs Pillow") from err
        with PILImage.open(io.BytesIO(image.data)) as im:
            return np.asarray(im.convert("RGB"), dtype=np.uint8).copy()
    if image.format not in (Img.FORMAT_RAW, Img.FORMAT_UNKNOWN):
        raise ValueError(f"unsupported image format {Img.Format.Name(image.format)}")
    channels = {Img.PIXEL_FORMAT_RGB_U8: 3, Img.PIXEL_FORMAT_RGBA_U8: 4, Img.PIXEL_FORMAT_GREYSCALE_U8: 1}
    c = channels.get(image.pixel_format)
    if c is None:
        raise ValueError(f"unsupported pixel format {Img.PixelFormat.Name(image.pixel_format)}")
    rows, cols = int(image.rows), int(image.cols)
    if rows <= 0 or cols <= 0 or len(image.data) != rows * cols * c:
        raise ValueError(f"image data of {len(image.data)} bytes does not match {rows}x{cols}x{c}")
    arr = np.frombuffer(image.data, np.uint8).reshape(rows, cols, c)
    if c == 1:
        arr = np.repeat(arr, 3, axis=2)
    return np.ascontiguousarray(arr[:, :, :3])


class RealSenseCamera:
    """An Intel RealSense colour stream (the paper's D435i) read on a background thread."""

    def __init__(self, width: int = 640, height: int = 480, fps: int = 15, serial: str | None = None) -> None:
        self.width, self.height, self.fps, self.serial = width, height, fps, serial
        self._pipeline = None
        self._frame: np.ndarray | None = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def open(self) -> None:
        """Start streaming; BackendError if pyrealsense2 is missing or no camera is found."""
        try:
            import pyrealsense2 as rs
        except ImportError as err:
            raise BackendError(
                "the RealSense camera needs the optional extra pyrealsense2: pip install 'decision-nav[realsense]' "
                "(or use --camera spot for Spot's own cameras)"
            ) from err
        cfg = rs.config()
        if self.serial:
            cfg.enable_device(self.serial)
        cfg.enable_stream(rs.stream.color, self.width, self.height, rs.format.rgb8, self.fps)
        pipeline = rs.pipeline()
        try:
            pipeline.start(cfg)
        except RuntimeError as err:
            raise BackendError(f"no RealSense camera could be started: {err}") from err
        self._pipeline = pipeline
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="realsense", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                frames = self._pipeline.wait_for_frames(1000)
            except RuntimeError as err:
                log.warning("RealSense: %s", err)
                time.sleep(0.1)
                continue
            color = frames.get_color_frame()
            if color:
                arr = np.asanyarray(color.get_data()).copy()
                with self._lock:
                    self._frame = arr

    def latest_frame(self) -> np.ndarray | None:
        with self._lock:
            return self._frame

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        if self._pipeline is not None:
            self._pipeline.stop()
            self._pipeline = None
