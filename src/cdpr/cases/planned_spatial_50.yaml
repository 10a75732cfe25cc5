name: planned_spatial_50
title: "IPAnema 2 along a spline through three poses, planned time-optimally (stiffness bound 50 N/m), followed with LBSC"
robot: ipanema2
trajectory:
  type: time_optimal
  waypoints: [[0.0, 0.0, 3.0, 0.0, 0.0, 0.0], [0.4, 0.2, 3.3, 0.0, 0.0, 0.1], [0.8, -0.2, 3.0, 0.05, 0.0, 0.0]]
  sigma_min: 50.0
  tension_limits: [20.0, 140.0]
  gridpoints: 101
duration: 1.5
control_period: 0.001
metrics_window: [0.0, 1.5]
plant: {type: own, step: 0.0001, winch_mode: length}
controller:
  kp: 400.0
  kd: 40.0
  tension_method: lbsc
  tension_options: {sigma_min: 4500.0, tension_min: 40.0}
disturbance: null
notes:
  purpose: >
    Beyond the paper (issue 22, docs/planning.md): a 0.9 m spatial path with a turn of the
    platform, as fast as the cables allow, rest to rest, planned by cdpr.time_optimal when the
    case loads, with the stiffness bound lambda_min(sym K) >= 50 N/m along the motion.
  waypoints: "Chosen: from the home pose up and sideways with a 0.1 rad turn about z, and back down at 0.8 m."
  tension_limits: "The plan keeps the tensions within 20-140 N of the robot's 0-200 N: headroom for the feedback and for LBSC, whose bound asks for more tension than the least-cost distribution."
  gains: "Kp = 400 1/s^2, Kd = 40 1/s: critically damped at 20 rad/s for the ideal force model."
  lbsc: "The bound 4500 N/m of spatial_lbsc, with tensions of at least 40 N: with 20 kN/m cables, 10 N is half a millimetre of stretch, less than the tracking error of so fast a motion."
  duration: "1.5 s: the planned motion (about 1 s) and the rest after it."
