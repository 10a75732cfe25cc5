name: point_mass_lbsc
title: Planar point mass (2T, 4 cables) point to point under a disturbance, with LBSC
robot: planar_point
trajectory: {type: quintic, start: [0.4, 0.4], end: [0.6, 0.6], duration: 2.0}
initial_pose: [0.4, 0.4]
duration: 2.0
control_period: 0.001
metrics_window: [0.5, 1.7]
plant: {type: own, step: 0.0001, winch_mode: length}
controller:
  kp: 100.0
  kd: 20.0
  tension_method: lbsc
  tension_options: {sigma_min: 1100.0}
disturbance: {type: sinusoid, amplitude: [2.0, 2.0], frequency: 2.0, start: 0.5, end: 1.5}
notes:
  purpose: "The paper says it also ran point-mass cases but shows none; this is one."
  trajectory: "Rest-to-rest quintic across the frame's centre in 2 s."
  sigma_min: >
    1100 N/m: above the elastic stiffness at the least tensions (about 1000 N/m) and below the
    largest reachable (about 1250 N/m), so LBSC has to raise the pretension all along.
  disturbance: "2 N on x and y at 2 Hz for 0.5 s to 1.5 s (the platform weighs 0.5 kg)."
