name: tracking_lbsc_encoders
title: Trajectory tracking with LBSC, sigma_min = 50 N/m, the controller sensing only its encoders
robot: paper_planar
trajectory: {type: line, start: [0.55, 0.5, 0.0], velocity: [0.0, 0.1, 0.0]}
initial_pose: [0.5, 0.5, 0.0]
duration: 2.0
control_period: 0.001
metrics_window: [0.5, 1.7]
plant: {type: own, step: 0.0001, winch_mode: length}
controller:
  kp: [100.0, 100.0, 100.0]
  kd: [20.0, 20.0, 20.0]
  tension_method: lbsc
  tension_options: {sigma_min: 50.0}
sensing:
  type: encoders
  length_resolution: 6.1359e-06
  velocity_filter: {type: lowpass, cutoff: 50.0}
disturbance: null
notes:
  trajectory: "Given: x = 0.55 m, y = 0.5 + 0.1 t m, phi = 0, starting from (0.5, 0.5, 0)."
  sensing: >
    Beyond the paper, which hands its controller the pose: the case tracking_lbsc with a controller
    that knows only the quantised encoder count of each winch, relative to the home pose (0.5, 0.5, 0)
    where the encoders were zeroed, and estimates its pose by forward kinematics every control period
    and its twist by a 50 Hz low-pass of the finite difference (docs/sensing.md). The resolution is
    that of a plausible drive for this 1 m robot: a 20 mm drum, a 5:1 gear and a 4096-count encoder,
    2 pi 0.02 / (5 * 4096) = 6.14 um of cable per count.
  duration: "Not given. 2 s: the reference moves 0.2 m, and the disturbance case needs 0.5 s to 1.5 s and the decay after it."
  gains: >
    Not given. Kp = 100 1/s^2, Kd = 20 1/s on every coordinate: critically damped at 10 rad/s
    for the ideal force model (force winches, the paper's eq. 3). With this case's length
    winches the cables' elasticity adds stiffness the controller does not model: the loop is no
    longer critically damped and the initial transient overshoots, as in tracking_lbsc.
  control_period: "Not given. 1 kHz, a usual rate for cable robot control (and the co-simulation's exchange rate)."
  plant_step: "Not given. 0.1 ms (RK4): ten plant steps per control period, well resolved for the 1000 N/m cables."
  winch_mode: "As tracking_lbsc: 'length', each winch holds a rest length l_i(X_d) - t_i/k_i."
  tension_method: "As tracking_lbsc: LBSC, least sum of tensions within [1, 100] N with lambda_min(sym K) >= 50."
paper:
  tensions_positive: true
  bound_met: true
  sigma_min: 50.0
