name: sag_fibre_straight
title: "CoGiRo with its 4 mm fibre ropes: a 2 m line, the straight-cable controller on the sagging plant"
robot: cogiro_sag_straight
trajectory: {type: quintic, start: [-1.0, 0.0, 2.0, 0.0, 0.0, 0.0], end: [1.0, 0.0, 2.0, 0.0, 0.0, 0.0], duration: 2.0}
initial_pose: [-1.0, 0.0, 2.0, 0.0, 0.0, 0.0]
duration: 3.0
control_period: 0.01
metrics_window: [2.5, 3.0]
plant: {type: own, step: 0.0005, winch_mode: length, robot: cogiro_sag}
controller:
  kp: 100.0
  kd: 20.0
  tension_method: qp
disturbance: null
notes:
  purpose: >
    What sag costs a controller (issue 23, reproduction (a)): the same plant, cogiro_sag (CoGiRo's
    geometry with 4 mm UHMWPE fibre ropes, 0.011 kg/m, EA 500 kN, each cable a quasi-static elastic
    catenary in the own plant), the same motion, gains and tension method; sag_fibre_straight and
    sag_fibre_aware differ only in the controller's model.
  controller_model: "cogiro_sag_straight: the same geometry, platform, limits and EA as the plant's robot, its cables massless and straight (stiffness EA over the home length); it commands l(X_d) - t/k and believes its tensions act along the chords."
  trajectory: "A 2 m point-to-point line along x through the home pose at z = 2 m, rest to rest in 2 s (quintic), then 1 s held; the metrics window 2.5-3 s is the held pose."
  gains: >
    Kp = 100 1/s^2, Kd = 20 1/s on every coordinate, critically damped for the ideal force model, as the
    other cases; with these length winches the cables' elasticity adds stiffness the controller does not
    model, so the transient overshoots.
  control_period: >
    10 ms (100 Hz), longer than the other cases' 1 ms: the sag-aware tension distribution is a
    Python sequential linearisation (about 20-50 ms per step), and the reproduction's time is
    bounded; the cables' stiffness (about 52 kN/m) and the 91 kg platform give modes near 5-15
    Hz, which the 0.5 ms plant step resolves.
  tension_method: "qp (least squares tensions within 100-5000 N): continuous along the motion, served with sag."
  winch_mode: "'length': the winch holds a rest length, which with sag is the catenary's unstrained length."
