name: tracking_torque
title: "Paper tracking (Fig. 6's case) with torque-controlled winch drivetrains (paper_planar_winches)"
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
notes:
  purpose: >
    The paper's tracking case (tracking: the same trajectory, start, gains, tension method and
    plant step) with the winches as drives (issue 21): the controller commands each motor's
    torque and the plant integrates the motors' angles and speeds, the drum paying the elastic
    cable out or in. With ideal force sources ('force') this case is the paper's eq. (3)
    model; the difference between the two runs is what the drivetrain costs (docs/winches.md
    gives the numbers measured). 'type: mujoco' runs the MuJoCo construction of the drives
    instead (a reel per cable coupled to its tendon), which agrees with the own plant.
  robot: >
    paper_planar_winches: paper_planar with a winch drivetrain on every cable (its notes give
    the values and why).
  winch_mode: >
    'torque': tau_i = (r/G) t_i plus the feed-forward of the drum's inertia and friction at
    the motor speed and acceleration the commanded motion asks for (docs/winches.md). The
    controller knows the platform's pose (pose sensing), not the motors' angles.
  plant_step: >
    0.1 ms (RK4), as the other cases: it resolves the 9 Hz winch-and-cable mode and the
    smooth Coulomb friction's time constant J omega_s / tau_c = 0.3 ms (the plant checks it).
  trajectory: "As tracking: x = 0.55 m, y = 0.5 + 0.1 t m, phi = 0, starting from (0.5, 0.5, 0)."
  gains: "As tracking: Kp = 100 1/s^2, Kd = 20 1/s on every coordinate."
  tension_method: "As tracking: least sum of tensions within [1, 100] N."
