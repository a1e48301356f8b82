"""The nodes of the stack: each a pure core (testable without a bus) plus a thin zenoh adapter.

| node          | core                 | subscribes                      | publishes / serves                 |
|---------------|----------------------|---------------------------------|------------------------------------|
| camera        | `CameraCore`         | (the robot backend)             | camera/rgb, odom, fix              |
| localization  | `LocalizationCore`   | odom, fix, intention            | pose                               |
| planner       | `PlannerCore`        | pose, supervisor/state, controller/state | intention; goal, status queryables |
| controller    | `ControllerCore`     | camera/rgb, intention, pose, supervisor/state | cmd/controller, controller/state |
| supervisor    | `SupervisorCore`     | cmd/<sources>, camera/rgb, pose | cmd/safe, supervisor/state; sends to the robot |
"""
