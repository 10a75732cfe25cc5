name: pulleys_spatial_pulleys
title: "IPAnema 2 tracking half a circle with LBSC on a robot with pulleys, controlled with the pulley model (ipanema2_pulleys)"
robot: ipanema2_pulleys
trajectory: {type: circle, center: [0.0, 0.0, 3.0, 0.0, 0.0, 0.0], radius: 0.2, period: 4.0, axes: [0, 1]}
initial_pose: [0.18, 0.0, 3.0, 0.0, 0.0, 0.02]
duration: 2.0
control_period: 0.001
metrics_window: [0.5, 1.7]
plant: {type: own, step: 0.0001, winch_mode: length, robot: ipanema2_pulleys}
controller:
  kp: 100.0
  kd: 20.0
  tension_method: lbsc
  tension_options: {sigma_min: 4500.0, tension_min: 10.0}
disturbance: null
notes:
  purpose: >
    What an unmodelled pulley costs (issue 20) on a published spatial robot: spatial_lbsc's
    motion (the same circle, start, gains, bound, winches and plant step) without its
    disturbance, so that the pulleys are the only thing the controller's model gets wrong, on
    the real robot ipanema2_pulleys (IPAnema 2 with a 25 mm exit pulley at every anchor). The
    three cases pulleys_spatial_point, _homed and _pulleys differ only in the controller's model.
  controller_model: >
    ipanema2_pulleys, the plant's own robot: the controller models the pulleys (lengths, directions and stiffness).
  plant: >
    The own plant on plant.robot = ipanema2_pulleys (its cable forces from the pulley
    kinematics). 'type: mujoco' runs the MuJoCo virtual prototype instead, on the same robot.
  trajectory: "As spatial_lbsc: a 0.2 m circle about the home pose in 4 s, orientation held; start 2 cm and 0.02 rad off it."
  gains: >
    As spatial_lbsc: Kp = 100 1/s^2, Kd = 20 1/s, critically damped for the ideal force model;
    with these length winches the initial transient overshoots, as there.
  winch_mode: >
    'length', as spatial_lbsc: each winch holds the rest length l_i(X_d) - t_i/k_i of the
    controller's model, so a length the model has wrong becomes a tension error of k_i times it
    in the plant (20 kN/m here: 1 mm is 20 N).
  tension_min: "As spatial_lbsc: 10 N, so that no cable the controller commands is slack."
  sigma_min: "As spatial_lbsc: 4500 N/m on the unweighted smallest eigenvalue."
  disturbance: "None: spatial_lbsc's 20 N disturbance would add its own tension changes to the pulleys' effect."
