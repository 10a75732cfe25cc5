name: spatial_lbsc
title: IPAnema 2 (3R3T, 8 cables) tracking half a circle under a disturbance, with LBSC
robot: ipanema2
trajectory: {type: circle, center: [0.0, 0.0, 3.0, 0.0, 0.0, 0.0], radius: 0.2, period: 4.0, axes: [0, 1]}
initial_pose: [0.18, 0.0, 3.0, 0.0, 0.0, 0.02]
duration: 2.0
control_period: 0.001
metrics_window: [0.5, 1.7]
plant: {type: own, step: 0.0001, winch_mode: length}
controller:
  kp: 100.0
  kd: 20.0
  tension_method: lbsc
  tension_options: {sigma_min: 4500.0, tension_min: 10.0}
disturbance: {type: sinusoid, amplitude: [0.0, 20.0, 0.0, 0.0, 0.0, 0.0], frequency: 2.0, start: 0.5, end: 1.5}
notes:
  purpose: "The paper says it also ran spatial cases but shows none; this is one, on a published robot."
  trajectory: "A 0.2 m circle about the home pose in 4 s, orientation held; start 2 cm and 0.02 rad off it."
  gains: >
    As in the planar cases: critically damped at 10 rad/s for the ideal force model (force
    winches); with this case's length winches the cables' elasticity adds stiffness the
    controller does not model, and the initial transient overshoots.
  tension_min: "10 N instead of the model's 0 N: in length mode a cable at 0 N is slack and adds no stiffness."
  sigma_min: >
    4500 N/m on the unweighted smallest eigenvalue: near the largest reachable here (about
    4900 N/m at the least tensions, since on this robot tension lowers the smallest eigenvalue),
    so the bound becomes active wherever the disturbance or the motion needs more tension.
  disturbance: "20 N along y for 0.5 s to 1.5 s at 2 Hz: the paper's 5 N scaled to the 10 kg platform."
