name: tracking_torque_encoders
title: "Paper tracking with torque-controlled winch drivetrains (paper_planar_winches), the controller sensing only its encoders"
robot: paper_planar_winches
trajectory: {type: line, start: [0.55, 0.5, 0.0], velocity: [0.0, 0.1, 0.0]}
initial_pose: [0.5, 0.5, 0.0]
duration: 2.0
control_period: 0.001
metrics_window: [0.5, 1.7]
plant: {type: own, step: 0.0001, winch_mode: torque}
controller:
  kp: [100.0, 100.0, 100.0]
  kd: [20.0, 20.0, 20.0]
  tension_method: lp
sensing:
  type: encoders
  velocity_filter: {type: lowpass, cutoff: 50.0}
disturbance: null
notes:
  purpose: >
    tracking_torque with a controller that knows only its drives: it commands each motor's
    torque and receives each winch's quantised encoder count, the plant a robot's stand-in on
    both sides. Across processes (cdpr serve-plant / cdpr control) the plant's states carry
    the counts and its commands the motor torques (protocol version 4, docs/protocol.md).
  robot: >
    paper_planar_winches: paper_planar with a winch drivetrain on every cable (its notes give
    the values and why).
  winch_mode: >
    As tracking_torque: 'torque', tau_i = (r/G) t_i plus the feed-forward of the drum's inertia
    and friction at the motor speed and acceleration the commanded motion asks for
    (docs/winches.md), computed here from the estimated pose and twist.
  sensing: >
    Beyond the paper: the encoder count of each winch relative to the home pose (0.5, 0.5, 0)
    where the encoders were zeroed. The resolution is not written: it comes from the winches
    (2 pi r / (G encoder_counts) = 2 pi 0.025 / (10 * 4096) = 3.8 um of cable per count,
    docs/sensing.md). The pose by forward kinematics every control period, the twist by a
    50 Hz low-pass of the finite difference, as tracking_lbsc_encoders. As there, the encoder
    counts the cable's length (the stretch of the elastic cable is not told apart: docs/sensing.md).
  plant_step: "As tracking_torque: 0.1 ms (RK4), which resolves the drives' friction and speed limiter (the plant checks it)."
  trajectory: "As tracking: x = 0.55 m, y = 0.5 + 0.1 t m, phi = 0, starting from (0.5, 0.5, 0)."
  gains: "As tracking: Kp = 100 1/s^2, Kd = 20 1/s on every coordinate."
  tension_method: "As tracking: least sum of tensions within [1, 100] N."
