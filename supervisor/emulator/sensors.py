# ruff: noqa: N802, RUF012  (gRPC method names come from the protos; response_types are read-only tables)
"""The emulator's sensor services: robot-state (power, e-stop, odometry frame tree) and image."""

from __future__ import annotations

import io
import logging

import grpc
from bosdyn.api import image_pb2, image_service_pb2_grpc, robot_state_pb2, robot_state_service_pb2_grpc
from bosdyn.client.math_helpers import Quat, SE3Pose

from supervisor.emulator.robot import EmulatedRobot
from supervisor.emulator.rpc import ServiceBase, ns, rpc
from supervisor.world import as_rgb_frame

log = logging.getLogger(__name__)


class RobotState(ServiceBase, robot_state_service_pb2_grpc.RobotStateServiceServicer):
    response_types = {"GetRobotState": robot_state_pb2.RobotStateResponse}

    @rpc()
    def GetRobotState(self, req, ctx, resp):
        robot = self.robot
        with robot.lock:
            pose, (vx, vy, vyaw), motors, reason = robot.pose, robot.velocity, robot.motors_on, robot.estopped
        now = ns(robot.robot_time())
        st = resp.robot_state
        P = robot_state_pb2.PowerState
        st.power_state.timestamp.FromNanoseconds(now)
        st.power_state.motor_power_state = P.MOTOR_POWER_STATE_ON if motors else P.MOTOR_POWER_STATE_OFF
        st.power_state.shore_power_state = P.SHORE_POWER_STATE_OFF
        E = robot_state_pb2.EStopState
        e = st.estop_states.add(name="software_estop", type=E.TYPE_SOFTWARE, state_description=reason)
        e.state = E.STATE_ESTOPPED if reason else E.STATE_NOT_ESTOPPED
        e.timestamp.FromNanoseconds(now)
        ks = st.kinematic_state
        ks.acquisition_timestamp.FromNanoseconds(now)
        odom_tform_body = SE3Pose(pose.x, pose.y, 0.0, Quat.from_yaw(pose.yaw))
        body_tform_odom = odom_tform_body.inverse().to_proto()
        edges = ks.transforms_snapshot.child_to_parent_edge_map
        edges["body"].parent_frame_name = ""
        for frame in ("odom", "vision"):
            edges[frame].parent_frame_name = "body"
            edges[frame].parent_tform_child.CopyFrom(body_tform_odom)
        for vel in (ks.velocity_of_body_in_odom, ks.velocity_of_body_in_vision):
            vel.linear.x, vel.linear.y, vel.angular.z = vx, vy, vyaw


class Image(ServiceBase, image_service_pb2_grpc.ImageServiceServicer):
    response_types = {
        "GetImage": image_pb2.GetImageResponse,
        "ListImageSources": image_pb2.ListImageSourcesResponse,
    }

    @rpc()
    def ListImageSources(self, req, ctx, resp):
        for name in self.robot.config.image_sources:
            src = resp.image_sources.add(name=name, image_type=image_pb2.ImageSource.IMAGE_TYPE_VISUAL)
            src.pixel_formats.append(image_pb2.Image.PIXEL_FORMAT_RGB_U8)

    @rpc()
    def GetImage(self, req, ctx, resp):
        for ir in req.image_requests:
            out = resp.image_responses.add()
            out.source.name = ir.image_source_name
            if ir.image_source_name not in self.robot.config.image_sources:
                out.status = out.STATUS_UNKNOWN_CAMERA
                continue
            raw = self.robot.latest_frame()
            try:
                frame = as_rgb_frame(raw)
            except ValueError as err:
                log.warning("emulator: no camera frame: %s", err)
                out.status = out.STATUS_IMAGE_DATA_ERROR
                continue
            img = out.shot.image
            img.rows, img.cols = frame.shape[0], frame.shape[1]
            out.source.rows, out.source.cols = img.rows, img.cols
            out.source.image_type = image_pb2.ImageSource.IMAGE_TYPE_VISUAL
            img.pixel_format = image_pb2.Image.PIXEL_FORMAT_RGB_U8
            img.format, img.data = image_pb2.Image.FORMAT_RAW, frame.tobytes()
            if ir.image_format == image_pb2.Image.FORMAT_JPEG:
                data = _jpeg(frame, ir.quality_percent or 75)
                if data is not None:
                    img.format, img.data = image_pb2.Image.FORMAT_JPEG, data
            out.shot.acquisition_time.FromNanoseconds(ns(self.robot.robot_time()))
            out.shot.frame_name_image_sensor = ir.image_source_name
            out.status = out.STATUS_OK


def _jpeg(frame, quality: float) -> bytes | None:
    try:
        from PIL import Image as PILImage
    except ImportError:
        return None
    buf = io.BytesIO()
    PILImage.fromarray(frame).save(buf, format="JPEG", quality=int(max(1, min(100, quality))))
    return buf.getvalue()


def add_sensor_services(server: grpc.Server, robot: EmulatedRobot) -> None:
    """Register robot-state and image on `server`."""
    robot_state_service_pb2_grpc.add_RobotStateServiceServicer_to_server(RobotState(robot), server)
    image_service_pb2_grpc.add_ImageServiceServicer_to_server(Image(robot), server)
