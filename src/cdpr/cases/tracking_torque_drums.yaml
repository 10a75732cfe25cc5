name: tracking_torque_drums
title: "Paper tracking with torque-controlled winches, the controller knowing only the drums' encoders"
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
disturbance: null
sensing: {type: encoders}
notes:
  purpose: >
    tracking_torque (the paper's tracking case on torque-controlled drivetrains) with encoder
    sensing: the controller receives only the drums' encoder counts and estimates the pose by
    forward kinematics every control period (docs/sensing.md). In torque mode a drum's encoder
    counts the cable paid out (the rest length), not the elastic cable's geometric length: the
    estimator adds the stretch of its tension estimate (the commanded tensions through a
    low-pass, docs/sensing.md gives why and the numbers against the pose-sensing run).
  sensing: >
    The resolution is the drums': 2 pi r / (G counts) = 3.835 um for paper_planar_winches
    (25 mm drum, 10:1, 4096 counts), taken from the robot; the encoders are zeroed at the home
    pose with every cable at its minimum tension (where the plant starts).
  name: >
    Not tracking_torque_encoders: that name is left to the two-process (UDP) path's case.
