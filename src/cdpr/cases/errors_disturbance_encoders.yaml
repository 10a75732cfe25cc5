name: errors_disturbance_encoders
title: "Disturbance rejection without LBSC on plants with plausible model errors, the controller sensing only its encoders (paper Fig. 8, perturbed)"
robot: paper_planar
trajectory: {type: line, start: [0.55, 0.5, 0.0], velocity: [0.0, 0.1, 0.0]}
initial_pose: [0.5, 0.5, 0.0]
duration: 2.0
control_period: 0.001
metrics_window: [0.5, 1.7]
plant:
  type: own
  step: 0.0001
  winch_mode: length
  perturb: {anchors: 0.005, attachments: 0.001, stiffness: 0.10, mass: 0.10, inertia: 0.10}
controller:
  kp: [100.0, 100.0, 100.0]
  kd: [20.0, 20.0, 20.0]
  tension_method: lp
sensing:
  type: encoders
  length_resolution: 6.1359e-06
  velocity_filter: {type: lowpass, cutoff: 50.0}
  max_residual: 0.02
disturbance: {type: sinusoid, amplitude: [0.0, 5.0, 0.0], frequency: 2.0, start: 0.5, end: 1.5}
notes:
  sensing: >
    As disturbance_lbsc_encoders (a 20 mm drum, a 5:1 gear and a 4096-count encoder: 6.14 um of
    cable per count, zeroed at the home pose; docs/sensing.md). The encoders measure the
    perturbed plant's cables and the controller's forward kinematics reads them with its own
    model: its model errors enter the pose it estimates, as on a real robot. max_residual
    20 mm (the default 1 mm is for a model that is the plant): with anchors 5 mm off per
    coordinate the lengths fit no pose of the model to within a millimetre, the least-squares
    pose is still the best estimate there is, and 20 mm still refuses lengths no pose explains
    (when the first runs used 1 mm, 3 to 4 of 16 plants lost their estimate near the end of
    the path and the run ended as not completed).
  purpose: >
    Does LBSC's reduction of the peak error survive a plant that is not the controller's model
    (issue 21)? The paper's case disturbance (trajectory, start, gains, winches, plant step,
    disturbance, window as there), run by cdpr sweep on plants drawn from plant.perturb: one
    seeded draw per run. cdpr simulate runs the unperturbed plant (then it is disturbance).
  perturb: >
    Chosen as plausible for a laboratory robot: anchors measured to 5 mm and attachments to 1 mm
    (standard deviation per coordinate; a frame measured with a tape and a platform made on a
    machine tool), cable stiffness known to 10 % (it varies with the cable's length and load),
    the platform's mass and inertia to 10 %.
