# ruff: noqa: N802, RUF012  (gRPC method names come from the protos; response_types are read-only tables)
"""gRPC servicers of the Spot emulator: each turns a bosdyn request into an `EmulatedRobot` call.

Every reply copies the request header, stamps receive/response times on the robot clock and
sets `CODE_OK`. While the link is "dropped" every RPC fails with UNAVAILABLE; services other
than auth and robot-id require the token handed out by auth (metadata `authorization`).
"""

from __future__ import annotations

import logging
import math

import grpc
from bosdyn.api import (
    auth_pb2,
    auth_service_pb2_grpc,
    basic_command_pb2,
    directory_pb2,
    directory_service_pb2_grpc,
    estop_pb2,
    estop_service_pb2_grpc,
    lease_pb2,
    lease_service_pb2_grpc,
    power_pb2,
    power_service_pb2_grpc,
    robot_command_pb2,
    robot_command_service_pb2_grpc,
    robot_id_pb2,
    robot_id_service_pb2_grpc,
    time_sync_pb2,
    time_sync_service_pb2_grpc,
)

from supervisor.emulator.robot import EmulatedRobot
from supervisor.emulator.rpc import ServiceBase, ns, rpc
from supervisor.emulator.sensors import add_sensor_services

log = logging.getLogger(__name__)

# (service name, service type, authority): what the directory lists.
SERVICES = (
    ("auth", "bosdyn.api.AuthService", "auth.spot.robot"),
    ("directory", "bosdyn.api.DirectoryService", "api.spot.robot"),
    ("robot-id", "bosdyn.api.RobotIdService", "id.spot.robot"),
    ("time-sync", "bosdyn.api.TimeSyncService", "api.spot.robot"),
    ("estop", "bosdyn.api.EstopService", "estop.spot.robot"),
    ("lease", "bosdyn.api.LeaseService", "api.spot.robot"),
    ("power", "bosdyn.api.PowerService", "power.spot.robot"),
    ("robot-state", "bosdyn.api.RobotStateService", "state.spot.robot"),
    ("robot-command", "bosdyn.api.RobotCommandService", "command.spot.robot"),
    ("image", "bosdyn.api.ImageService", "api.spot.robot"),
)


class Auth(ServiceBase, auth_service_pb2_grpc.AuthServiceServicer):
    response_types = {"GetAuthToken": auth_pb2.GetAuthTokenResponse}

    @rpc(public=True)
    def GetAuthToken(self, req, ctx, resp):
        token = (
            self.robot.refresh_token(req.token) if req.token else self.robot.authenticate(req.username, req.password)
        )
        if token is None:
            resp.status = resp.STATUS_INVALID_TOKEN if req.token else resp.STATUS_INVALID_LOGIN
        else:
            resp.status, resp.token = resp.STATUS_OK, token


class Directory(ServiceBase, directory_service_pb2_grpc.DirectoryServiceServicer):
    response_types = {
        "ListServiceEntries": directory_pb2.ListServiceEntriesResponse,
        "GetServiceEntry": directory_pb2.GetServiceEntryResponse,
    }

    @staticmethod
    def _entry(msg, name, kind, authority):
        msg.name, msg.type, msg.authority = name, kind, authority
        msg.user_token_required = name not in ("auth", "robot-id")

    @rpc()
    def ListServiceEntries(self, req, ctx, resp):
        for name, kind, authority in SERVICES:
            self._entry(resp.service_entries.add(), name, kind, authority)

    @rpc()
    def GetServiceEntry(self, req, ctx, resp):
        for name, kind, authority in SERVICES:
            if name == req.service_name:
                self._entry(resp.service_entry, name, kind, authority)
                resp.status = resp.STATUS_OK
                return
        resp.status = resp.STATUS_NONEXISTENT_SERVICE


class RobotId(ServiceBase, robot_id_service_pb2_grpc.RobotIdServiceServicer):
    response_types = {"GetRobotId": robot_id_pb2.RobotIdResponse}

    @rpc(public=True)
    def GetRobotId(self, req, ctx, resp):
        cfg = self.robot.config
        rid = resp.robot_id
        rid.serial_number, rid.species, rid.version, rid.nickname = cfg.serial_number, "spot", "V3", cfg.nickname
        rid.software_release.version.major_version = 5
        rid.software_release.version.minor_version = 2
        rid.software_release.name = "decision-nav emulator"


class TimeSync(ServiceBase, time_sync_service_pb2_grpc.TimeSyncServiceServicer):
    response_types = {"TimeSyncUpdate": time_sync_pb2.TimeSyncUpdateResponse}

    @rpc()
    def TimeSyncUpdate(self, req, ctx, resp):
        robot = self.robot
        resp.clock_identifier = robot.clock_identifier
        rt = req.previous_round_trip
        if req.clock_identifier != robot.clock_identifier or not req.HasField("previous_round_trip"):
            resp.state.status = time_sync_pb2.TimeSyncState.STATUS_MORE_SAMPLES_NEEDED
            return
        ctx_, srx, stx, crx = (t.ToNanoseconds() for t in (rt.client_tx, rt.server_rx, rt.server_tx, rt.client_rx))
        skew = ((srx - ctx_) + (stx - crx)) // 2
        rtt = max(0, (crx - ctx_) - (stx - srx))
        resp.state.status = time_sync_pb2.TimeSyncState.STATUS_OK
        resp.state.best_estimate.clock_skew.FromNanoseconds(skew)
        resp.state.best_estimate.round_trip_time.FromNanoseconds(rtt)
        resp.state.measurement_time.FromNanoseconds(ns(robot.robot_time()))
        resp.previous_estimate.CopyFrom(resp.state.best_estimate)


class Estop(ServiceBase, estop_service_pb2_grpc.EstopServiceServicer):
    response_types = {
        "GetEstopConfig": estop_pb2.GetEstopConfigResponse,
        "SetEstopConfig": estop_pb2.SetEstopConfigResponse,
        "RegisterEstopEndpoint": estop_pb2.RegisterEstopEndpointResponse,
        "DeregisterEstopEndpoint": estop_pb2.DeregisterEstopEndpointResponse,
        "EstopCheckIn": estop_pb2.EstopCheckInResponse,
        "GetEstopSystemStatus": estop_pb2.GetEstopSystemStatusResponse,
    }

    @rpc()
    def GetEstopConfig(self, req, ctx, resp):
        resp.request.CopyFrom(req)
        resp.active_config.CopyFrom(self.robot.estop_config())

    @rpc()
    def SetEstopConfig(self, req, ctx, resp):
        resp.request.CopyFrom(req)
        resp.status = self.robot.set_estop_config(req.config, req.target_config_id)
        resp.active_config.CopyFrom(self.robot.estop_config())

    @rpc()
    def RegisterEstopEndpoint(self, req, ctx, resp):
        resp.request.CopyFrom(req)
        status, endpoint = self.robot.register_endpoint(req)
        resp.status = status
        if endpoint is not None:
            resp.new_endpoint.CopyFrom(endpoint)

    @rpc()
    def DeregisterEstopEndpoint(self, req, ctx, resp):
        resp.request.CopyFrom(req)
        resp.status = self.robot.deregister_endpoint(req.target_endpoint.unique_id)

    @rpc()
    def EstopCheckIn(self, req, ctx, resp):
        resp.request.CopyFrom(req)
        resp.status, resp.challenge = self.robot.estop_check_in(req)

    @rpc()
    def GetEstopSystemStatus(self, req, ctx, resp):
        resp.status.CopyFrom(self.robot.estop_status())


class LeaseService(ServiceBase, lease_service_pb2_grpc.LeaseServiceServicer):
    response_types = {
        "AcquireLease": lease_pb2.AcquireLeaseResponse,
        "TakeLease": lease_pb2.TakeLeaseResponse,
        "ReturnLease": lease_pb2.ReturnLeaseResponse,
        "RetainLease": lease_pb2.RetainLeaseResponse,
        "ListLeases": lease_pb2.ListLeasesResponse,
    }

    def _grant(self, req, resp, take):
        status, lease, owner = self.robot.acquire_lease(req.resource, req.header.client_name, take=take)
        resp.status = {"OK": resp.STATUS_OK, "INVALID_RESOURCE": resp.STATUS_INVALID_RESOURCE}.get(
            status, getattr(resp, "STATUS_RESOURCE_ALREADY_CLAIMED", resp.STATUS_UNKNOWN)
        )
        if lease is not None:
            resp.lease.CopyFrom(lease)
        if owner is not None:
            resp.lease_owner.CopyFrom(owner)

    @rpc()
    def AcquireLease(self, req, ctx, resp):
        self._grant(req, resp, take=False)

    @rpc()
    def TakeLease(self, req, ctx, resp):
        self._grant(req, resp, take=True)

    @rpc()
    def ReturnLease(self, req, ctx, resp):
        resp.status = resp.STATUS_OK if self.robot.return_lease(req.lease) else resp.STATUS_NOT_ACTIVE_LEASE

    @rpc()
    def RetainLease(self, req, ctx, resp):
        resp.lease_use_result.CopyFrom(self.robot.use_lease(req.lease))

    @rpc()
    def ListLeases(self, req, ctx, resp):
        pass


class Power(ServiceBase, power_service_pb2_grpc.PowerServiceServicer):
    response_types = {
        "PowerCommand": power_pb2.PowerCommandResponse,
        "PowerCommandFeedback": power_pb2.PowerCommandFeedbackResponse,
    }

    @rpc()
    def PowerCommand(self, req, ctx, resp):
        resp.lease_use_result.CopyFrom(self.robot.use_lease(req.lease))
        if resp.lease_use_result.status != lease_pb2.LeaseUseResult.STATUS_OK:
            resp.status = power_pb2.STATUS_INTERNAL_ERROR
            return
        P = power_pb2.PowerCommandRequest
        if req.request not in (P.REQUEST_ON_MOTORS, P.REQUEST_OFF_MOTORS):
            resp.status = power_pb2.STATUS_INTERNAL_ERROR
            return
        result = self.robot.power(req.request == P.REQUEST_ON_MOTORS)
        resp.status = power_pb2.STATUS_SUCCESS if result[0] == "OK" else power_pb2.STATUS_ESTOPPED
        resp.power_command_id = result[1]
        resp.license_status = 1  # LicenseInfo.STATUS_VALID

    @rpc()
    def PowerCommandFeedback(self, req, ctx, resp):
        resp.status = power_pb2.STATUS_SUCCESS


_CMD_STATUS = robot_command_pb2.RobotCommandResponse
_FB = basic_command_pb2.RobotCommandFeedbackStatus


class RobotCommand(ServiceBase, robot_command_service_pb2_grpc.RobotCommandServiceServicer):
    response_types = {
        "RobotCommand": robot_command_pb2.RobotCommandResponse,
        "RobotCommandFeedback": robot_command_pb2.RobotCommandFeedbackResponse,
        "ClearBehaviorFault": robot_command_pb2.ClearBehaviorFaultResponse,
    }

    def _parse(self, command):
        """(kind, vx, vrot, end_time or None) or (None, status name, message)."""
        if command.HasField("full_body_command"):
            which = command.full_body_command.WhichOneof("command")
            if which in ("stop_request", "safe_power_off_request"):
                return (which.removesuffix("_request"), 0.0, 0.0, None)
            return (None, "UNSUPPORTED", f"full-body command {which} not emulated")
        if not command.HasField("synchronized_command"):
            return (None, "INVALID_REQUEST", "empty command")
        sc = command.synchronized_command
        if sc.HasField("arm_command") or sc.HasField("gripper_command"):
            return (None, "UNSUPPORTED", "the emulated Spot has no arm")
        mc = sc.mobility_command
        which = mc.WhichOneof("command")
        if which in ("stand_request", "sit_request", "stop_request"):
            return (which.removesuffix("_request"), 0.0, 0.0, None)
        if which != "se2_velocity_request":
            return (None, "UNSUPPORTED", f"mobility command {which} not emulated")
        vr = mc.se2_velocity_request
        lx, ly, w = vr.velocity.linear.x, vr.velocity.linear.y, vr.velocity.angular
        frame = vr.se2_frame_name or "body"
        if frame in ("odom", "vision"):
            yaw = self.robot.pose.yaw
            lx = math.cos(yaw) * lx + math.sin(yaw) * ly
        elif frame not in ("body", "flat_body"):
            return (None, "UNKNOWN_FRAME", f"unknown frame {frame!r}")
        end = vr.end_time.ToNanoseconds() / 1e9 if vr.HasField("end_time") else None
        return ("velocity", lx, w, end)

    @rpc()
    def RobotCommand(self, req, ctx, resp):
        resp.lease_use_result.CopyFrom(self.robot.use_lease(req.lease))
        if resp.lease_use_result.status != lease_pb2.LeaseUseResult.STATUS_OK:
            return
        parsed = self._parse(req.command)
        if parsed[0] is None:
            resp.status, resp.message = getattr(_CMD_STATUS, "STATUS_" + parsed[1]), parsed[2]
            return
        status, message, cid = self.robot.command(*parsed)
        resp.status, resp.message, resp.robot_command_id = getattr(_CMD_STATUS, "STATUS_" + status), message, cid

    @rpc()
    def RobotCommandFeedback(self, req, ctx, resp):
        kind, status = self.robot.command_status(req.robot_command_id)
        code = {
            "PROCESSING": _FB.STATUS_PROCESSING,
            "OVERRIDDEN": _FB.STATUS_COMMAND_OVERRIDDEN,
            "TIMED_OUT": _FB.STATUS_COMMAND_TIMED_OUT,
        }.get(status, _FB.STATUS_UNKNOWN)
        fb = resp.feedback
        if kind == "stop":
            fb.full_body_feedback.status = code
            fb.full_body_feedback.stop_feedback.SetInParent()
        elif kind == "safe_power_off":
            fb.full_body_feedback.status = code
            S = basic_command_pb2.SafePowerOffCommand.Feedback
            fb.full_body_feedback.safe_power_off_feedback.status = (
                S.STATUS_IN_PROGRESS if self.robot.motors_on else S.STATUS_POWERED_OFF
            )
        elif kind:
            mob = fb.synchronized_feedback.mobility_command_feedback
            mob.status = code
            if kind == "stand":
                S = basic_command_pb2.StandCommand.Feedback
                mob.stand_feedback.status = S.STATUS_IS_STANDING if self.robot.standing else S.STATUS_IN_PROGRESS
                mob.stand_feedback.standing_state = S.STANDING_CONTROLLED
            elif kind == "sit":
                S = basic_command_pb2.SitCommand.Feedback
                mob.sit_feedback.status = S.STATUS_IN_PROGRESS if self.robot.standing else S.STATUS_IS_SITTING
            elif kind == "velocity":
                mob.se2_velocity_feedback.SetInParent()
            else:
                mob.stop_feedback.SetInParent()

    @rpc()
    def ClearBehaviorFault(self, req, ctx, resp):
        resp.lease_use_result.CopyFrom(self.robot.use_lease(req.lease))
        resp.status = resp.STATUS_CLEARED


def add_all(server: grpc.Server, robot: EmulatedRobot) -> None:
    """Register every emulated service on `server`."""
    pairs = (
        (Auth, auth_service_pb2_grpc.add_AuthServiceServicer_to_server),
        (Directory, directory_service_pb2_grpc.add_DirectoryServiceServicer_to_server),
        (RobotId, robot_id_service_pb2_grpc.add_RobotIdServiceServicer_to_server),
        (TimeSync, time_sync_service_pb2_grpc.add_TimeSyncServiceServicer_to_server),
        (Estop, estop_service_pb2_grpc.add_EstopServiceServicer_to_server),
        (LeaseService, lease_service_pb2_grpc.add_LeaseServiceServicer_to_server),
        (Power, power_service_pb2_grpc.add_PowerServiceServicer_to_server),
        (RobotCommand, robot_command_service_pb2_grpc.add_RobotCommandServiceServicer_to_server),
    )
    for cls, add in pairs:
        add(cls(robot), server)
    add_sensor_services(server, robot)
