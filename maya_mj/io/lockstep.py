"""An outside planner on the control port, driven in lockstep: for scoring and for tests.

The free-running simulator (``python -m maya_mj ... control_port=``) applies whatever
control message is newest, so what a remote planner scores depends on how fast it answers.
A score must not. :class:`LockstepPlanner` serves the same VEHICLES stream and takes the
same CONTROL messages, so any client of ``maya_mj.io.client`` (the example lane keeper
among them) works unchanged, but it holds the simulation at every control tick until the
client has answered the frame it was sent. The score is then the same however slow the
client or the machine.

A client that does not connect within ``connect_timeout`` s, or that leaves a frame
unanswered for ``reply_timeout`` s, is an error naming the port; a malformed control
message is dropped by the receiver (logged and counted) and the wait goes on.
"""

from __future__ import annotations

import threading
import time

from maya_mj.io.client import Controls, parse_control, parse_url
from maya_mj.io.protocol import Message, encode
from maya_mj.io.tcp import TcpPublisher, TcpReceiver


class RemotePlannerError(RuntimeError):
    """The outside planner did not connect or did not answer in time."""


class LockstepPlanner:
    """A planner ``(observation, info) -> controls`` that relays to an outside process.

    ``info["sim"]`` must be the live simulation: the client receives the VEHICLES message
    of its state (``maya_mj.io.streams.vehicles_message``), exactly as on ``log_port``.
    """

    def __init__(
        self,
        log_port: str,
        control_port: str,
        connect_timeout: float = 30.0,
        reply_timeout: float = 10.0,
    ) -> None:
        vehicles, control = parse_url(log_port), parse_url(control_port)
        for name, endpoint in (("log_port", vehicles), ("control_port", control)):
            if endpoint.scheme != "tcp":
                raise ValueError(f"{name}={endpoint.url}: lockstep scoring runs over tcp://")
        self.connect_timeout, self.reply_timeout = connect_timeout, reply_timeout
        self._publisher = TcpPublisher(vehicles.host, vehicles.port, queue_frames=2)
        self._receiver = TcpReceiver(self._on_control, control.host, control.port)
        self._answer = threading.Condition()
        self._latest: Controls | None = None
        self._answers = 0
        self.frames_sent = 0
        self._ego = None  # the frames' watch on the ego slot (streams.EgoWatch), made at once

    @property
    def urls(self) -> dict[str, str]:
        return {"log_port": self._publisher.url, "control_port": self._receiver.url}

    def _on_control(self, message: Message) -> None:
        controls = parse_control(message)
        with self._answer:
            self._latest = controls
            self._answers += 1
            self._answer.notify_all()

    def _wait_for_client(self) -> None:
        deadline = time.monotonic() + self.connect_timeout
        while self._publisher.stats.clients < 1 or self._receiver.stats.clients < 1:
            if time.monotonic() > deadline:
                raise RemotePlannerError(
                    f"no planner connected to log_port={self.urls['log_port']} and "
                    f"control_port={self.urls['control_port']} within {self.connect_timeout:g} s"
                )
            time.sleep(0.01)

    def __call__(self, observation: dict, info: dict) -> dict:
        from maya_mj.io.streams import EgoWatch, vehicles_message

        if self.frames_sent == 0:
            self._wait_for_client()
            self._ego = EgoWatch()
        with self._answer:
            answered = self._answers
        self._publisher.publish(encode(vehicles_message(info["sim"], self._ego)))
        self.frames_sent += 1
        with self._answer:
            if not self._answer.wait_for(
                lambda: self._answers > answered, timeout=self.reply_timeout
            ):
                raise RemotePlannerError(
                    f"the planner on control_port={self.urls['control_port']} did not answer "
                    f"the vehicles frame at t={info['sim'].time:.2f} s within "
                    f"{self.reply_timeout:g} s"
                )
            return dict(self._latest.__dict__)

    def close(self) -> None:
        self._publisher.close()
        self._receiver.close()

    def __enter__(self) -> LockstepPlanner:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
