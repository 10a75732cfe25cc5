name: planned_tracking_50
title: "The paper's line planned time-optimally (5-80 N, stiffness bound 50 N/m), followed with LBSC"
robot: paper_planar
trajectory: {type: time_optimal, waypoints: [[0.55, 0.5, 0.0], [0.55, 0.6, 0.0]], sigma_min: 50.0, tension_limits: [5.0, 80.0], gridpoints: 101}
duration: 0.3
control_period: 0.001
metrics_window: [0.0, 0.3]
plant: {type: own, step: 0.0001, winch_mode: length}
controller:
  kp: [400.0, 400.0, 400.0]
  kd: [40.0, 40.0, 40.0]
  tension_method: lbsc
  tension_options: {sigma_min: 50.0, tension_min: 5.0}
disturbance: null
notes:
  purpose: >
    Beyond the paper (issue 22, docs/planning.md): the paper's 0.1 m line as fast as the cables
    allow, rest to rest, planned by cdpr.time_optimal when the case loads, with the stiffness bound lambda_min(sym K) >= 50 N/m along the motion.
  tension_limits: >
    The plan keeps the tensions within 5-80 N of the robot's 1-100 N: the rest is the feedback's
    headroom (a plan at the limits leaves the controller none to correct an error with).
  gains: >
    Kp = 400 1/s^2, Kd = 40 1/s (critically damped at 20 rad/s for the ideal force model):
    the motion lasts tens of milliseconds.
  winch_mode: "'length', as the paper's cases: the cables' elasticity acts (and can resonate)."
  duration: "0.3 s: the planned motion (under 0.12 s) and the rest after it."
