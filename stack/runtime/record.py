"""Recording every message of a run as a rosbag2 / MCAP bag, and reading it back.

A bag is a directory (`metadata.yaml` + one `.mcap` file) that ROS 2 tools,
Foxglove and `rosbags` open. Topic names are the keys without the `decision`
prefix (`decision/spot/camera/rgb` -> `/spot/camera/rgb`); message types are the
ROS 2 types of `stack.runtime.messages`, with the `decision_msgs` definitions embedded.
The zenoh attachment (sequence number, publisher id) is not kept: the bag's
log time is the receive time, the header stamp the publisher's.

Samples arrive on zenoh threads; the recorder queues them and one writer
thread writes them, so a slow disk never delays a node. A full queue drops
(and counts) samples rather than block.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from core.errors import UserError
from stack.runtime import messages as m
from stack.runtime.bus import Bus, DropCounter
from stack.runtime.keys import Keys

log = logging.getLogger(__name__)


class RecordingError(UserError):
    """A bag that cannot be written or read."""


def default_bag_path(root: str | Path = "runs") -> Path:
    """`runs/run-YYYYmmdd-HHMMSS` (not yet existing)."""
    return Path(root) / time.strftime("run-%Y%m%d-%H%M%S")


class Recorder:
    """Records every stack message of one robot to `path` (a new rosbag2 directory)."""

    def __init__(self, bus: Bus, path: str | Path, max_queue: int = 2000) -> None:
        self.bus = bus.child("recorder")
        self.keys: Keys = bus.keys
        self.path = Path(path)
        if self.path.exists():
            raise RecordingError(f"recording path {self.path} already exists; pick a new one")
        self.drops = DropCounter("recorder")
        self._queue: queue.Queue = queue.Queue(max_queue)
        self._conns: dict[str, Any] = {}
        self.count = 0
        self._writer = None
        self._thread = threading.Thread(target=self._run, name="recorder", daemon=True)
        self._stop = threading.Event()

    def start(self) -> Recorder:
        from rosbags.rosbag2 import StoragePlugin, Writer

        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = Writer(self.path, version=8, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self.bus.subscribe_raw(self.keys.all, self._on_sample)
        self._thread.start()
        return self

    def _on_sample(self, key: str, payload: bytes, _attachment: bytes | None) -> None:
        try:
            self._queue.put_nowait((key, payload, time.time_ns()))
        except queue.Full:
            self.drops.drop("queue_full", key)

    def _connection(self, key: str):
        conn = self._conns.get(key)
        if conn is None:
            kind = self.keys.kind_of(key)
            topic = self.keys.topic_of(key)
            if kind is None or topic is None:
                return None
            conn = self._writer.add_connection(topic, kind.ros_type, typestore=m.typestore())
            self._conns[key] = conn
        return conn

    def _run(self) -> None:
        while not (self._stop.is_set() and self._queue.empty()):
            try:
                key, payload, t_ns = self._queue.get(timeout=0.1)
            except queue.Empty:
                continue
            try:
                conn = self._connection(key)
                if conn is None:
                    self.drops.drop("unknown_key", key)
                    continue
                self._writer.write(conn, t_ns, payload)
                self.count += 1
            except Exception as err:  # a bad sample must not end the recording
                self.drops.drop("write", f"{key}: {err}")

    def close(self) -> None:
        self.bus.close()
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(5.0)
        self.drops.flush()
        if self._writer is not None:
            self._writer.close()
            self._writer = None
            log.info("recorded %d messages to %s", self.count, self.path)

    def __enter__(self) -> Recorder:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass(frozen=True)
class Recorded:
    """One message of a bag: the key it was published on, receive time (ns), the decoded message."""

    key: str
    t_ns: int
    msg: Any
    payload: bytes


def check_bag(path: str | Path) -> Path:
    """`path` as a bag, checked before anything connects or renders: RecordingError (one line, naming the
    path) when there is nothing there or it is not a bag rosbags can open."""
    path = Path(path)
    if not path.exists():
        raise RecordingError(f"no such bag: {path} (give a bag directory written by `decision-nav run`)")
    from rosbags.rosbag2 import Reader

    try:
        reader = Reader(path)
        reader.open()
    except Exception as err:  # rosbags raises its own error types for foreign files
        why = " ".join(str(err).split()) or type(err).__name__
        raise RecordingError(f"{path} is not a bag written by `decision-nav run`: {why}") from None
    reader.close()
    return path


def read_bag(path: str | Path, robot: str | None = None) -> Iterator[Recorded]:
    """The messages of a bag in time order; undecodable ones are skipped with a warning."""
    from rosbags.rosbag2 import Reader

    path = Path(path)
    if not path.exists():
        raise RecordingError(f"no recording at {path}")
    by_type = {k.ros_type: k for k in m.MESSAGE_TYPES}
    try:
        reader = Reader(path)
        reader.open()
    except Exception as err:  # rosbags raises its own error types for foreign files
        raise RecordingError(f"cannot open recording {path}: {err}") from None
    try:
        for conn, t_ns, raw in reader.messages():
            parts = conn.topic.strip("/").split("/", 1)
            if len(parts) != 2 or (robot is not None and parts[0] != robot):
                continue
            key = f"decision/{parts[0]}/{parts[1]}"
            kind = by_type.get(conn.msgtype)
            if kind is None:
                continue
            try:
                msg = m.decode(kind, bytes(raw))
            except m.MessageError as err:
                log.warning("skipping an undecodable %s at %d: %s", conn.topic, t_ns, err)
                continue
            yield Recorded(key, t_ns, msg, bytes(raw))
    finally:
        reader.close()
