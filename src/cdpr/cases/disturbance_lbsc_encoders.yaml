name: disturbance_lbsc_encoders
title: Disturbance rejection with LBSC, sigma_min = 50 N/m, the controller sensing only its encoders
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
disturbance: {type: sinusoid, amplitude: [0.0, 5.0, 0.0], frequency: 2.0, start: 0.5, end: 1.5}
notes:
  sensing: >
    Beyond the paper, which hands its controller the pose: the case disturbance_lbsc with a
    controller that knows only the quantised encoder count of each winch, relative to the home pose
    (0.5, 0.5, 0) where the encoders were zeroed, as tracking_lbsc_encoders (a 20 mm drum, a 5:1
    gear and a 4096-count encoder: 6.14 um of cable per count; docs/sensing.md).
  disturbance: "Given: F_x = 0, F_y = 5 sin(4 pi t) N for 0.5 s < t < 1.5 s, at the plate's reference point (its centre)."
  trajectory: "Given: x = 0.55 m, y = 0.5 + 0.1 t m, phi = 0, starting from (0.5, 0.5, 0)."
  duration: "Not given. 2 s: the reference moves 0.2 m, and the disturbance case needs 0.5 s to 1.5 s and the decay after it."
  gains: >
    Not given. Kp = 100 1/s^2, Kd = 20 1/s on every coordinate: critically damped at 10 rad/s
    for the ideal force model (force winches, the paper's eq. 3), in which the 0.05 m initial
    offset decays as (1 + 10 t) exp(-10 t) without overshoot, to 4% of it by t = 0.5 s when the
    disturbance starts, as the paper's Figs. 6(b) and 8(b) suggest. With this case's length
    winches the cables' elasticity adds stiffness the controller does not model: the loop is no
    longer critically damped and the initial transient overshoots (the error swings past zero
    before it decays; report.md gives by how much). Per unit mass the gains are 100 N/m of
    feedback stiffness, of the order of the cables' own, so that what LBSC changes is not
    drowned by feedback.
  control_period: "Not given. 1 kHz, a usual rate for cable robot control (and the co-simulation's exchange rate)."
  plant_step: "Not given. 0.1 ms (RK4): ten plant steps per control period, well resolved for the 1000 N/m cables."
  winch_mode: >
    Not given. 'length': each winch holds a rest length l_i(X_d) - t_i/k_i so the cables' own
    elasticity resists a deviation, the set-up in which stiffness (and pretension) affects
    disturbance rejection at all. With ideal force sources ('force') the cables' elasticity
    does not act and the stiffness has nothing to act through; both modes are run and
    report.md compares them.
  tension_method: >
    LBSC (eq. 25 as intended): least sum of tensions within [1, 100] N such that the smallest
    eigenvalue of sym(K) is at least 50 (unweighted, as the paper: for this plate the smallest
    eigenvalue is the rotational one, in N m/rad).
paper:
  tensions_positive: true
  bound_met: true
  sigma_min: 50.0
  max_error_m: 0.0023
