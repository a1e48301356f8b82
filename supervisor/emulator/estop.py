"""The emulated robot's E-Stop system: configuration, endpoints, challenge/response check-ins, timeouts.

A mixin of `EmulatedRobot` (it uses its lock, motor state and event log). An endpoint that
misses its timeout, one at a stop level, none registered, or an injected trip cut motor power.
"""

from __future__ import annotations

import ctypes
import random
import time
import uuid
from dataclasses import dataclass, field

from bosdyn.api import estop_pb2

LEVEL_NONE = estop_pb2.ESTOP_LEVEL_NONE
LEVEL_CUT = estop_pb2.ESTOP_LEVEL_CUT
REQUIRED_ROLE = "PDB_rooted"


@dataclass
class EndpointState:
    proto: estop_pb2.EstopEndpoint
    level: int = LEVEL_CUT
    last_valid: float = field(default_factory=time.monotonic)
    challenge: int = field(default_factory=lambda: random.getrandbits(63))

    @property
    def timeout(self) -> float:
        return self.proto.timeout.seconds + self.proto.timeout.nanos * 1e-9


def _response_to(challenge: int) -> int:
    return ctypes.c_ulonglong(~challenge).value


class EstopMixin:
    """E-Stop services of the emulated robot (state set up in `EmulatedRobot.__init__`)."""

    def estop_config(self) -> estop_pb2.EstopConfig:
        with self.lock:
            return estop_pb2.EstopConfig.FromString(self._estop_config.SerializeToString())

    def set_estop_config(self, config: estop_pb2.EstopConfig, target_id: str) -> int:
        """Replace the e-stop configuration; a SetEstopConfigResponse status."""
        with self.lock:
            if target_id != self._estop_config.unique_id:
                return estop_pb2.SetEstopConfigResponse.STATUS_INVALID_ID
            if self.motors_on:
                return estop_pb2.SetEstopConfigResponse.STATUS_MOTORS_ON
            new = estop_pb2.EstopConfig()
            new.CopyFrom(config)
            for ep in new.endpoints:
                if not ep.unique_id:
                    ep.unique_id = uuid.uuid4().hex[:8]
            new.unique_id = uuid.uuid4().hex[:8]
            self._estop_config = new
            self._endpoints.clear()
            return estop_pb2.SetEstopConfigResponse.STATUS_SUCCESS

    def register_endpoint(self, req: estop_pb2.RegisterEstopEndpointRequest):
        """(RegisterEstopEndpointResponse status, registered endpoint or None)."""
        R = estop_pb2.RegisterEstopEndpointResponse
        with self.lock:
            if req.target_config_id != self._estop_config.unique_id:
                return R.STATUS_CONFIG_MISMATCH, None
            target = req.target_endpoint
            for ep in self._estop_config.endpoints:
                if (target.unique_id and ep.unique_id == target.unique_id) or (
                    not target.unique_id and ep.role == target.role
                ):
                    uid = ep.unique_id
                    ep.CopyFrom(req.new_endpoint)
                    ep.unique_id = uid
                    if ep.timeout.seconds == 0 and ep.timeout.nanos == 0:
                        return R.STATUS_INVALID_ENDPOINT, None
                    self._endpoints[uid] = EndpointState(estop_pb2.EstopEndpoint.FromString(ep.SerializeToString()))
                    self._event(f"e-stop endpoint {ep.name!r} registered")
                    return R.STATUS_SUCCESS, ep
            return R.STATUS_ENDPOINT_MISMATCH, None

    def deregister_endpoint(self, unique_id: str) -> int:
        with self.lock:
            if self.motors_on:
                return estop_pb2.DeregisterEstopEndpointResponse.STATUS_MOTORS_ON
            if self._endpoints.pop(unique_id, None) is None:
                return estop_pb2.DeregisterEstopEndpointResponse.STATUS_ENDPOINT_MISMATCH
            return estop_pb2.DeregisterEstopEndpointResponse.STATUS_SUCCESS

    def estop_check_in(self, req: estop_pb2.EstopCheckInRequest) -> tuple[int, int]:
        """(EstopCheckInResponse status, new challenge)."""
        C = estop_pb2.EstopCheckInResponse
        with self.lock:
            ep = self._endpoints.get(req.endpoint.unique_id)
            if ep is None:
                return C.STATUS_ENDPOINT_UNKNOWN, 0
            ok = req.challenge == ep.challenge and req.response == _response_to(ep.challenge)
            if ok:
                ep.level = req.stop_level
                ep.last_valid = time.monotonic()
            ep.challenge = random.getrandbits(63)
            self._update_estop()
            return (C.STATUS_OK if ok else C.STATUS_INCORRECT_CHALLENGE_RESPONSE), ep.challenge

    def _update_estop(self) -> None:
        """Recompute the e-stop level; a stop cuts motor power."""
        now = time.monotonic()
        reason = ""
        if self._estop_tripped:
            reason = self._estop_tripped
        elif not self._endpoints:
            reason = "no e-stop endpoint registered"
        else:
            for uid, ep in self._endpoints.items():
                if now - ep.last_valid > ep.timeout:
                    reason = f"e-stop endpoint {ep.proto.name or uid!r} timed out"
                    break
                if ep.level != LEVEL_NONE:
                    reason = (
                        f"e-stop endpoint {ep.proto.name or uid!r} at level {estop_pb2.EstopStopLevel.Name(ep.level)}"
                    )
                    break
        if reason and self.motors_on:
            self._event(f"e-stop: {reason}: motors cut")
            self.motors_on = False
            self.standing = False
            self._velocity = None
        self._estop_reason = reason

    def estop_status(self) -> estop_pb2.EstopSystemStatus:
        with self.lock:
            self._update_estop()
            st = estop_pb2.EstopSystemStatus(
                stop_level=LEVEL_CUT if self._estop_reason else LEVEL_NONE, stop_level_details=self._estop_reason
            )
            now = time.monotonic()
            for ep in self._endpoints.values():
                e = st.endpoints.add(stop_level=ep.level)
                e.endpoint.CopyFrom(ep.proto)
                e.time_since_valid_response.FromNanoseconds(int((now - ep.last_valid) * 1e9))
            return st

    @property
    def estopped(self) -> str:
        """The reason the robot is e-stopped, or "" when it is not."""
        with self.lock:
            self._update_estop()
            return self._estop_reason

    def trip_estop(self, reason: str = "e-stop tripped (fault injection)") -> None:
        with self.lock:
            self._estop_tripped = reason
            self._update_estop()

    def release_estop_trip(self) -> None:
        with self.lock:
            self._estop_tripped = ""
            self._update_estop()
