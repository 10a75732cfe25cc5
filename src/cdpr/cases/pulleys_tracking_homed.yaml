name: pulleys_tracking_homed
title: "Paper tracking with LBSC on a robot with pulleys, controlled with the point-anchor model homed (paper_planar_homed)"
robot: paper_planar_homed
trajectory: {type: line, start: [0.55, 0.5, 0.0], velocity: [0.0, 0.1, 0.0]}
initial_pose: [0.5, 0.5, 0.0]
duration: 2.0
control_period: 0.001
metrics_window: [0.5, 1.7]
plant: {type: own, step: 0.0001, winch_mode: length, robot: paper_planar_pulleys}
controller:
  kp: [100.0, 100.0, 100.0]
  kd: [20.0, 20.0, 20.0]
  tension_method: lbsc
  tension_options: {sigma_min: 50.0}
disturbance: null
notes:
  purpose: >
    What an unmodelled pulley costs (issue 20): the paper's tracking case with LBSC
    (tracking_lbsc: the same trajectory, start, gains, bound, winches and plant step) on the
    real robot paper_planar_pulleys, the paper's robot with a 25 mm exit pulley at every corner.
    The three cases pulleys_tracking_point, _homed and _pulleys differ only in the controller's
    model.
  controller_model: >
    paper_planar_homed: the point-anchor model with each cable's length referenced at the home pose (the start pose here), as homing the real robot would give it; the pulleys' wrap and exit points are still ignored away from home.
  plant: >
    The own plant on plant.robot = paper_planar_pulleys (its cable forces from the pulley
    kinematics). 'type: mujoco' runs the MuJoCo virtual prototype instead, on the same robot.
  trajectory: "As tracking_lbsc: x = 0.55 m, y = 0.5 + 0.1 t m, phi = 0, starting from (0.5, 0.5, 0)."
  gains: >
    As tracking_lbsc: Kp = 100 1/s^2, Kd = 20 1/s on every coordinate, critically damped for
    the ideal force model; with these length winches the initial transient overshoots, as there.
  winch_mode: >
    As tracking_lbsc, 'length': each winch holds the rest length l_i(X_d) - t_i/k_i of the
    controller's model, so a length the model has wrong becomes a tension error of k_i times it
    in the plant (1000 N/m here).
  tension_method: "As tracking_lbsc: LBSC with sigma_min = 50 (unweighted)."
