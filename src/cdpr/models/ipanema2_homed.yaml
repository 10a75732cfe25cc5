name: ipanema2-homed
description: >
  The point-anchor model of ipanema2_pulleys as a controller would use it after homing:
  ipanema2 (IPAnema 2, Fraunhofer IPA, CASPR's IPAnema_2) with each cable's length referenced at
  the home pose, i.e. a length_offset that makes its cable lengths there those of the robot with
  its exit pulleys. The pulleys themselves are not modelled.
motion: 3R3T
gravity: [0.0, 0.0, -9.81]
platform:
  mass: 10.0
  inertia: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
  center_of_mass: [0.0, 0.0, 0.5]
tension_limits: [0.0, 200.0]
cables:
  - {anchor: [-4.0, 3.0, 5.0], attachment: [-0.65, 0.125, 0.25], stiffness: 20000.0, length_offset: 0.025589}
  - {anchor: [4.0, 3.0, 5.0], attachment: [0.65, 0.125, 0.25], stiffness: 20000.0, length_offset: 0.025589}
  - {anchor: [4.0, -3.0, 5.0], attachment: [0.65, -0.125, 0.25], stiffness: 20000.0, length_offset: 0.025589}
  - {anchor: [-4.0, -3.0, 5.0], attachment: [-0.65, -0.125, 0.25], stiffness: 20000.0, length_offset: 0.025589}
  - {anchor: [-4.0, 3.0, 1.0], attachment: [-0.75, 0.10, 0.75], stiffness: 20000.0, length_offset: 0.004065}
  - {anchor: [4.0, 3.0, 1.0], attachment: [0.75, 0.10, 0.75], stiffness: 20000.0, length_offset: 0.004065}
  - {anchor: [4.0, -3.0, 1.0], attachment: [0.75, -0.10, 0.75], stiffness: 20000.0, length_offset: 0.004065}
  - {anchor: [-4.0, -3.0, 1.0], attachment: [-0.75, -0.10, 0.75], stiffness: 20000.0, length_offset: 0.004065}
home_pose: [0.0, 0.0, 3.0, 0.0, 0.0, 0.0]
notes:
  length_offset: >
    0.025589 m for the upper cables (1-4) and 0.004065 m for the lower ones (5-8), to 1 um: the
    cable length of ipanema2_pulleys at the home pose minus that of ipanema2 there (the wrap
    r beta plus the free segment, less the straight distance from the anchor), what homing the
    real robot at that pose would give a controller that models point anchors
    (tests/test_models.py recomputes them). They make the model's lengths right at home only:
    away from it the pulleys' wrap and exit point change with the pose.
  geometry: Anchors, attachments, mass, centre of mass and inertia from the references.
  tension_limits: 0 to 200 N as in the CASPR model.
  stiffness: >
    Not published with the geometry. 20 kN/m per cable: a 2.5 mm Dyneema cable (EA about
    100 kN) of about 5 m, the length at the home pose.
references:
  - "A. Pott, H. Mütherich, W. Kraus, V. Schmidt, P. Miermeister, A. Verl: IPAnema: a family of cable-driven parallel robots for industrial applications. Cable-Driven Parallel Robots, Mechanisms and Machine Science 12, Springer 2013, pp. 119-134."
  - "D. Lau, J. Eden, Y. Tan, D. Oetomo: CASPR: a comprehensive cable-robot analysis and simulation platform for the research of cable-driven parallel robots. IROS 2016 (model IPAnema_2)."
