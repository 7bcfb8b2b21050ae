"""The simulator's side of the streams: what goes out on each port, and when.

- ``log_port``: every vehicle's state each ``log_frequency`` × 10 ms (the readout rate),
  one array per field, one row per vehicle.
- ``log_port_lidar``: the ego's LIDAR scan each ``log_lidar_frequency`` × 10 ms.
- ``log_port_image``: the ego's three camera images and the ground truth (in meta) each
  ``log_image_frequency`` × 10 ms.
- ``log_port_hd_map``: the HD map with the lights' states each
  ``log_hd_map_frequency`` × 10 ms, and once when a reader's first frame goes out.
- ``control_port``: CONTROL messages in; the newest valid one drives the ego vehicle in
  place of its planner.

The ego is whichever vehicle holds the ego slot. When it leaves the map (the end of a
finite road) or loses its lane (a crash), another vehicle takes the slot a moment later: a
handover. Each VEHICLES frame says so (:class:`EgoWatch`: ``ego_handovers`` counts them,
``ego_previous`` and ``ego_left`` name the last ego to leave and why), and the control
port forgets the controls it holds at every change of the slot, so that the new ego is
driven by its planner until a control message comes after the change.

Each port takes ``tcp://HOST:PORT`` or ``shm://NAME``. Drop policy: a TCP reader gets its
own queue of ``queue_frames`` frames; when it is full the oldest is dropped. A shared-memory
ring of ``ring_slots`` slots is overwritten in turn, and a reader that falls behind skips
ahead; both count what was dropped. Nothing on any port can stall the simulation.
"""

from __future__ import annotations

import logging
import sys
import threading
from dataclasses import dataclass

import numpy as np

from maya_mj.io.client import Controls, parse_control, parse_url
from maya_mj.io.protocol import Message, MessageType, ProtocolError, encode
from maya_mj.io.shm import RingError, RingReader, RingWriter
from maya_mj.io.tcp import RateLimitedLog, TcpPublisher, TcpReceiver

log = logging.getLogger(__name__)

KINDS = ("car", "suv", "truck")
# VehicleFrame fields sent as arrays, with their wire dtypes.
VEHICLE_FIELDS = {
    "uid": np.int64,
    "s": np.float64,
    "d": np.float64,
    "heading": np.float32,
    "x": np.float64,
    "y": np.float64,
    "yaw": np.float32,
    "speed": np.float32,
    "accel": np.float32,
    "steer": np.float32,
    "throttle": np.float32,
    "brake": np.float32,
    "handbrake": np.float32,
    "signal_left": np.bool_,
    "signal_right": np.bool_,
    "lane_index": np.int32,
    "lane_offset": np.float32,  # m left of the lane's centre line
    "skid": np.bool_,
    "intent": np.int8,
}

# Each port's kind (the key of Streams.urls) and the StreamConfig option that names it.
PORT_OPTIONS = {
    "vehicles": "log_port",
    "lidar": "log_port_lidar",
    "image": "log_port_image",
    "hd_map": "log_port_hd_map",
    "control": "control_port",
}


@dataclass
class StreamConfig:
    log_port: str | None = None
    log_port_lidar: str | None = None
    log_port_image: str | None = None
    log_port_hd_map: str | None = None
    control_port: str | None = None
    log_frequency: int = 20  # × 10 ms
    log_lidar_frequency: int = 100
    log_image_frequency: int = 100
    log_hd_map_frequency: int = 5000
    queue_frames: int = 8
    ring_slots: int = 16
    ring_slot_bytes: int = 8 << 20
    # A shared secret the control port's TCP clients must send in their first frame (meta
    # "token"); None lets any client that can connect drive the ego.
    control_token: str | None = None

    def __post_init__(self) -> None:
        if self.control_token is not None:  # Hydra reads control_token=1234 as a number
            self.control_token = str(self.control_token)
        if self.control_token is not None and not str(self.control_port or "").startswith("tcp://"):
            raise ValueError(
                f"control_token: only a tcp:// control_port asks its clients for a token "
                f"(control_port={self.control_port}); a shm:// ring is open to this "
                "machine's users alone"
            )
        # Two ports on one endpoint: the second would take the first's address, or (a
        # stream and the control port on one ring) the control port would read the stream.
        seen: dict = {}
        for key in PORT_OPTIONS.values():
            url = getattr(self, key)
            if not url:
                continue
            endpoint = parse_url(url)
            place = (endpoint.scheme, endpoint.host, endpoint.port, endpoint.name)
            if (endpoint.scheme == "shm" or endpoint.port != 0) and place in seen:
                raise ValueError(f"{key}={url}: {seen[place]} is there already")
            seen[place] = key

    @property
    def any(self) -> bool:
        return any(getattr(self, key) for key in PORT_OPTIONS.values())


class EgoWatch:
    """Follows the vehicle in the ego slot from one look to the next, so that a stream can
    announce a handover instead of a client finding a stranger's uid in ``meta.ego``.

    A handover is counted when an ego leaves (``meta.ego`` is then None until the next
    vehicle takes the slot, at the next respawn with room, or at once on a reset). A count,
    not a one-frame flag: a reader that lost frames to the drop policy still sees it.
    """

    def __init__(self, sim=None) -> None:
        self.agent = sim.ego if sim is not None else None  # the ego of the last look
        self.handovers = 0
        self.previous: int | None = None  # uid of the last ego to leave
        self.reason: str | None = None  # why it left: its Agent.left
        self.left_at: float | None = None  # sim time of that look

    def update(self, sim) -> bool:
        """Look at the ego slot now; whether it holds another vehicle than at the last look
        (the ego left, or a new one came)."""
        ego = sim.ego
        if ego is self.agent:
            return False
        old, self.agent = self.agent, ego
        if old is not None:
            self.handovers += 1
            # A vehicle a reset dropped with the old world was replaced too.
            reason = old.left or "replaced"
            self.previous, self.reason, self.left_at = old.uid, reason, sim.time
        return True

    def meta(self) -> dict:
        return {
            "ego_handovers": self.handovers,
            "ego_previous": self.previous,
            "ego_left": self.reason,
            "ego_left_at": self.left_at,
        }


def vehicles_message(sim, ego: EgoWatch | None = None) -> Message:
    """Every vehicle's state now. ``ego``: the stream's watch on the ego slot, looked
    through now (without one, a stateless frame: no handover seen yet)."""
    if ego is None:
        ego = EgoWatch(sim)
    ego.update(sim)
    frames = sim.readout()
    arrays = {
        name: np.array([getattr(f, name) for f in frames], dtype=dtype)
        for name, dtype in VEHICLE_FIELDS.items()
    }
    arrays["kind"] = np.array([KINDS.index(f.kind) for f in frames], dtype=np.uint8)
    meta = {
        "time": sim.time,
        "scene": sim.map.name,
        "kinds": list(KINDS),
        "lane_ids": [f.lane_id for f in frames],
        "ego": sim.ego.uid if sim.ego is not None else None,
        **ego.meta(),
    }
    return Message(MessageType.VEHICLES, arrays, meta)


def lidar_message(sensors) -> Message:
    scan = sensors.scan()
    arrays = {
        "points": scan.points,
        "distance": scan.distance,
        "kind": scan.kind,
        "vehicle": scan.vehicle,
        "ray": scan.ray,
        "origin": scan.origin,
        "rotation": scan.rotation,
    }
    return Message(MessageType.LIDAR, arrays, {"time": sensors.sim.time})


def image_message(sensors) -> Message:
    images, truths = sensors.images()
    meta = {"time": sensors.sim.time, "vehicles": [t.to_json() for t in truths]}
    return Message(MessageType.IMAGE, dict(images), meta)


def map_message(sim) -> Message:
    from maya_mj.sensors.suite import map_snapshot

    return Message(MessageType.HD_MAP, {}, map_snapshot(sim))


def open_publisher(url: str, cfg: StreamConfig):
    endpoint = parse_url(url)
    if endpoint.scheme == "tcp":
        return TcpPublisher(endpoint.host, endpoint.port, cfg.queue_frames)
    return RingWriter(endpoint.name, cfg.ring_slots, cfg.ring_slot_bytes)


class _ShmControl:
    """Reads CONTROL frames from a ring that the client creates (it is the ring's writer)."""

    def __init__(self, name: str, on_message) -> None:
        self.name, self.on_message = name, on_message
        self.reader: RingReader | None = None
        self.rejected = 0
        self._warn = RateLimitedLog(log)

    def poll(self) -> None:
        if self.reader is None:
            try:
                self.reader = RingReader(self.name)
                self.reader.next = 0
            except RingError as error:
                if "no such ring" not in str(error):  # not yet made is fine; made wrong is not
                    self._warn.warning("%s", error)
                return
            except (OSError, ValueError) as error:  # not ours to read (another user's), ...
                self._warn.warning("shm://%s: cannot attach: %s", self.name, error)
                return
        while True:
            try:
                got = self.reader.poll()
            except ProtocolError as error:
                self.rejected += 1
                self._warn.warning("shm://%s: dropped a control frame: %s", self.name, error)
                continue
            except Exception as error:  # noqa: BLE001 - a ring gone bad: let go of it
                self.rejected += 1
                self._warn.warning("shm://%s: left the control ring: %s", self.name, error)
                self.reader.close()
                self.reader = None
                return
            if got is None:
                if self.reader.abandoned():  # its client left: attach to the next one's ring
                    self.reader.close()
                    self.reader = None
                return
            try:
                got[0].meta.pop("token", None)  # the token is the TCP port's; a ring is local
                self.on_message(got[0])
            except Exception as error:  # noqa: BLE001 - bad contents, or a handler's failure
                self.rejected += 1
                self._warn.warning("shm://%s: dropped a control message: %s", self.name, error)

    def close(self) -> None:
        if self.reader is not None:
            self.reader.close()


def show_transport_warnings() -> None:
    """Send the transports' warnings (a client dropped, and why) to stderr: the command
    line's logging config (Hydra's, disabled) would otherwise swallow them."""
    logger = logging.getLogger("maya_mj.io")
    # A logging config with disable_existing_loggers (Hydra's, for example) switches off
    # the transports' loggers, made at import: their records would never reach a handler.
    for name, existing in logging.root.manager.loggerDict.items():
        if isinstance(existing, logging.Logger) and (name + ".").startswith("maya_mj.io."):
            existing.disabled = False
    if logger.handlers or logging.getLogger().handlers:
        return  # the application shows them already
    handler = logging.StreamHandler()
    handler.setLevel(logging.WARNING)
    handler.setFormatter(logging.Formatter("%(name)s: %(levelname)s: %(message)s"))
    logger.addHandler(handler)
    if logger.getEffectiveLevel() > logging.WARNING:  # Hydra's disabled config: ERROR
        logger.setLevel(logging.WARNING)


class Streams:
    """Publishes the configured streams after each simulation step and applies the newest
    control message to the ego vehicle."""

    def __init__(self, sim, cfg: StreamConfig, sensors=None) -> None:
        show_transport_warnings()
        self.sim, self.cfg, self.sensors = sim, cfg, sensors
        self.publishers = {}
        for kind, key in PORT_OPTIONS.items():
            url = getattr(cfg, key)
            if kind != "control" and url:
                self.publishers[kind] = open_publisher(url, cfg)
        if ("lidar" in self.publishers or "image" in self.publishers) and sensors is None:
            raise ValueError("streams: the LIDAR and image ports need the ego's sensors")
        self._due = dict.fromkeys(self.publishers, 0.0)
        self._period = {
            "vehicles": cfg.log_frequency * 0.01,
            "lidar": cfg.log_lidar_frequency * 0.01,
            "image": cfg.log_image_frequency * 0.01,
            "hd_map": cfg.log_hd_map_frequency * 0.01,
        }
        self._control_lock = threading.Lock()
        self._latest: Controls | None = None
        self.controls_received = 0
        self.controls_stale = 0  # addressed to an ego that no longer holds the slot
        self.ego = EgoWatch(sim)
        self.control = None
        if cfg.control_port:
            endpoint = parse_url(cfg.control_port)
            if endpoint.scheme == "tcp":
                self.control = TcpReceiver(
                    self._on_control, endpoint.host, endpoint.port, token=cfg.control_token
                )
            else:
                self.control = _ShmControl(endpoint.name, self._on_control)
        self._map_clients = 0
        for kind, url in self.urls.items():  # a port the system chose (:0) is said
            if url != getattr(cfg, PORT_OPTIONS[kind]) and url.startswith("tcp://"):
                print(f"streams: {kind} on {url}", file=sys.stderr)

    def _on_control(self, message: Message) -> None:
        controls = parse_control(message)
        with self._control_lock:
            self._latest = controls
            self.controls_received += 1

    @property
    def urls(self) -> dict[str, str]:
        out = {kind: p.url for kind, p in self.publishers.items()}
        if self.control is not None:
            out["control"] = (
                self.control.url
                if isinstance(self.control, TcpReceiver)
                else f"shm://{self.control.name}"
            )
        return out

    def before_step(self) -> None:
        """Apply the newest control message (if any came) to the ego, unless it names
        another ego (``Controls.ego``): that one is stale, counted and dropped."""
        if isinstance(self.control, _ShmControl):
            self.control.poll()
        self._watch_ego()
        with self._control_lock:
            latest = self._latest
            if latest is None:
                return
            ego = self.sim.ego
            if latest.ego is not None and (ego is None or latest.ego != ego.uid):
                self.controls_stale += 1
                self._latest = None
                return
            self.sim.ego_controls = latest

    def _watch_ego(self) -> None:
        """At a change of the ego slot, forget the controls meant for the vehicle that held
        it: the new ego is its planner's until a control message comes after the change."""
        if self.ego.update(self.sim):
            with self._control_lock:
                self._latest = None
                self.sim.ego_controls = None

    def after_step(self) -> None:
        self._watch_ego()  # a handover in this step shows in the frames it sends
        t = self.sim.time
        for kind, publisher in self.publishers.items():
            fresh_reader = (
                kind == "hd_map"
                and isinstance(publisher, TcpPublisher)
                and publisher.stats.clients > self._map_clients
            )
            if t >= self._due[kind] - 1e-9 or fresh_reader:
                self._due[kind] = t + self._period[kind]
                if kind == "hd_map" and isinstance(publisher, TcpPublisher):
                    self._map_clients = publisher.stats.clients
                publisher.publish(encode(self._message(kind)))

    def _message(self, kind: str) -> Message:
        if kind == "vehicles":
            return vehicles_message(self.sim, self.ego)
        if kind == "lidar":
            return lidar_message(self.sensors)
        if kind == "image":
            return image_message(self.sensors)
        return map_message(self.sim)

    def stats(self) -> dict:
        out = {}
        for kind, publisher in self.publishers.items():
            if isinstance(publisher, TcpPublisher):
                s = publisher.stats
                out[kind] = {"sent": s.sent, "dropped": s.dropped, "clients": s.clients}
            else:
                out[kind] = {"written": publisher.written}
        if self.control is not None:
            rejected = (
                self.control.stats.rejected
                if isinstance(self.control, TcpReceiver)
                else self.control.rejected
            )
            out["control"] = {
                "received": self.controls_received,
                "rejected": rejected,
                "stale": self.controls_stale,
            }
        return out

    def close(self) -> None:
        for publisher in self.publishers.values():
            publisher.close()
        if self.control is not None:
            self.control.close()
