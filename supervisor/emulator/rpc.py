"""What every emulated service shares: the `rpc` wrapper (link, token, header handling), `ServiceBase`
and `ns` (seconds -> nanoseconds). Both `services` and `sensors` import it, so the dependency between
those two goes one way: `services` imports `sensors` (its `add_all` registers the sensor services too).
"""

from __future__ import annotations

import functools
from typing import ClassVar

import grpc
from bosdyn.api import header_pb2

from supervisor.emulator.robot import EmulatedRobot


def ns(seconds: float) -> int:
    """Seconds as integer nanoseconds (the protos' timestamps)."""
    return round(seconds * 1e9)


def rpc(public: bool = False):
    """Wrap a servicer method `(self, request, context, response)`: link, token and header handling."""

    def wrap(method):
        @functools.wraps(method)
        def handler(self, request, context):
            robot: EmulatedRobot = self.robot
            if robot.link_dropped:
                context.abort(grpc.StatusCode.UNAVAILABLE, "link dropped (fault injection)")
            if not public:
                md = dict(context.invocation_metadata())
                token = md.get("authorization", "").removeprefix("Bearer ").strip()
                if not robot.token_valid(token):
                    context.abort(grpc.StatusCode.UNAUTHENTICATED, "invalid or missing user token")
            rx = robot.robot_time()
            response = self.response_types[method.__name__]()
            method(self, request, context, response)
            h = response.header
            h.request_header.CopyFrom(request.header)
            h.request_received_timestamp.FromNanoseconds(ns(rx))
            h.response_timestamp.FromNanoseconds(ns(robot.robot_time()))
            h.error.code = header_pb2.CommonError.CODE_OK
            return response

        return handler

    return wrap


class ServiceBase:
    """An emulated service: its robot, and the response type of each rpc method (`rpc` makes them)."""

    response_types: ClassVar[dict] = {}

    def __init__(self, robot: EmulatedRobot) -> None:
        self.robot = robot
