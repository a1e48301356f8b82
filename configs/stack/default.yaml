# decision-nav run --config FILE: every section and field with its default (stack/runtime/config.py, StackConfig).
# A file may give any subset; `--set section.field=value` overrides one value; command-line options win.
# `decision-nav demo` and `replay` read it too (docs/stack.md, CLI): every way of starting the stack builds its
# parts from these sections (stack/runtime/compose.py, the composition root).
# tests/stack/runtime/test_stack_config.py checks that this file loads and equals StackConfig().

# run: the run itself (RunSection; the `decision-nav run` options of the same names win over these)
run:
  robot: sim
  name: spot
  map_path: null
  goal: null
  start: null
  split: false
  hostname: null
  spot_port: null
  spot_ca: null
  checkpoint: null
  record: null
  duration_s: null
  seed: 0
  rate_hz: 15.0
  respawn: true
  take_lease: false
  console_port: null

# bus: the launcher's zenoh session and its login (auth: false is --no-bus-auth)
bus:
  listen: ['tcp/127.0.0.1:7447']
  connect: []
  config_file: null
  auth: true
  credentials: null
  user: null

# behaviors: the controller node's turn in place and recovery (stack.runtime.behaviors.BehaviorConfig)
behaviors:
  turn:
    enabled: true
    trigger_deg: 100.0
    tolerance_deg: 15.0
    yaw_rate: 0.6
    timeout_s: 20.0
    recheck_s: 2.0
  recovery:
    enabled: true
    window_s: 6.0
    min_pose_progress_m: 0.5
    min_route_progress_m: 0.5
    backup_m: 0.5
    backup_speed: 0.3
    rotate_deg: 60.0
    rotate_rate: 0.6
    max_attempts: 3
    free_m: 2.0
    elevator_stall_m: 0.5
    elevator_min_speed: 0.02
    elevator_timeout_s: 180.0
  pose_timeout_s: 1.0
  supervisor_timeout_s: 1.0
  max_step_s: 0.5

# map: how the map file becomes a walkable graph (maps.loader.MapConfig; walk: a profile name or its fields)
map:
  default_level: 0.0
  walkable_highways: null
  elevator_link_m: 20.0
  place_snap_m: 30.0
  simplify: true
  walk:
    paths: [footway, pedestrian, path, steps, corridor, elevator, platform, living_street, service, track]
    foot_only: [cycleway, bridleway]
    roads: [residential, unclassified, road, tertiary, tertiary_link, secondary, secondary_link, primary, primary_link,
      trunk, trunk_link]
    allow_roads: false

# planner: route search and costs (planner.planner.PlannerConfig)
planner:
  walk_speed_mps: 1.0
  stairs_speed_mps: 0.5
  elevator_wait_s: 20.0
  elevator_s_per_level: 6.0
  turn_threshold_deg: 35.0
  heading_window_m: 3.0
  max_snap_m: 25.0
  search: auto
  astar_max_nodes: 2000
  uturn_penalty_s: 10.0
  merge_turns_m: 8.0

# tracker: following the route: turns, arrival, replanning (planner.tracker.TrackerConfig)
tracker:
  turn_lead_m: 4.0
  turn_exit_m: 1.5
  turn_exit_max_m: 6.0
  turn_done_deg: 30.0
  hysteresis_m: 1.0
  elevator_approach_m: 3.0
  elevator_exit_m: 2.0
  off_route_m: 4.0
  missed_turn_m: 3.0
  sigma_k: 1.0
  replan_after: 2
  replan: true
  back_window_m: 6.0
  ahead_window_m: 12.0
  arrive_m: 1.0
  arrive_sigma_max_m: 1.0
  level_tol: 0.5

# localizer: the particle filter (localization.config.LocalizerConfig)
localizer:
  num_particles: 400
  odom_scale_sigma: 0.02
  odom_lateral_sigma: 0.03
  odom_trans_floor_m: 0.005
  odom_rot_sigma: 0.05
  odom_yaw_drift_per_m: 0.004
  odom_yaw_floor_rad: 0.002
  scale_prior_sigma: 0.04
  scale_walk_per_m: 0.001
  drift_prior_sigma: 0.008
  drift_walk_per_m: 0.0002
  max_odom_step_m: 3.0
  max_odom_step_rad: 1.5
  grid_resolution_m: 0.25
  grid_margin_m: 30.0
  wall_sigma_m: 0.35
  wall_floor: 0.001
  map_prior_ref_m: 0.5
  gate_chi2: 13.8
  gate_min_support: 0.01
  surprise_support: 0.5
  fix_outlier_prob: 0.05
  max_fix_sigma_m: 50.0
  max_fix_off_map_m: 25.0
  max_fix_latency_s: 1.0
  resample_ess_frac: 0.5
  roughen_xy_m: 0.05
  roughen_yaw_rad: 0.01
  regularize_frac: 0.0
  regularize_max_m: 1.0
  inject_fraction: 0.25
  inject_weight: 0.2
  surprise_weight: 0.1
  offmap_consistency: 0.3
  offmap_weight: 0.5
  reseed_sigma_factor: 1.2
  reseed_uniform_yaw: 0.2
  cluster_radius_m: 8.0
  lost_inject_fraction: 0.75
  lost_map_likelihood: 0.02
  lost_after_m: 3.0
  lost_spread_m: 15.0
  widen_sigma_m: 1.5
  route_reseed_window_m: 30.0
  confidence_scale_m: 4.0

# supervisor: the command gate: limits, watchdogs, sources (supervisor.config.SupervisorConfig; the stack's tight watchdogs)
supervisor:
  min_velocity: -0.5
  max_velocity: 1.2
  max_yaw_rate: 1.0
  max_accel: 1.0
  max_decel: 2.0
  max_yaw_accel: 3.0
  max_tick_dt: 0.2
  command_timeout_s: 0.3
  frame_timeout_s: 0.35
  pose_timeout_s: 0.35
  require_frames: true
  require_pose: true
  future_tolerance_s: 0.05
  controller_sources: [controller]
  teleop_sources: [teleop]
  teleop_hold_s: 2.0
  uncertainty_slow_std: 0.1
  uncertainty_stop_std: 0.4
  confidence_slow: 0.5
  confidence_stop: 0.15
  min_slow_factor: 0.3

# controller: the controller node (its frame rate is run.rate_hz, its behaviours the behaviors section)
controller:
  intention_timeout_s: 1.0

# camera: the camera node (frames at run.rate_hz)
camera:
  fix_hz: 1.0
