name: ipanema2
description: >
  IPAnema 2 (Fraunhofer IPA), a fully constrained spatial robot with 8 cables (3R3T),
  frame 8 m x 6 m x 5 m. Geometry and mass properties as published in the IPAnema family
  paper and modelled in CASPR's IPAnema_2 model (cable set 'original').
motion: 3R3T
gravity: [0.0, 0.0, -9.81]
platform:
  mass: 10.0
  inertia: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
  center_of_mass: [0.0, 0.0, 0.5]
tension_limits: [0.0, 200.0]
cables:
  - {anchor: [-4.0, 3.0, 5.0], attachment: [-0.65, 0.125, 0.25], stiffness: 20000.0}
  - {anchor: [4.0, 3.0, 5.0], attachment: [0.65, 0.125, 0.25], stiffness: 20000.0}
  - {anchor: [4.0, -3.0, 5.0], attachment: [0.65, -0.125, 0.25], stiffness: 20000.0}
  - {anchor: [-4.0, -3.0, 5.0], attachment: [-0.65, -0.125, 0.25], stiffness: 20000.0}
  - {anchor: [-4.0, 3.0, 1.0], attachment: [-0.75, 0.10, 0.75], stiffness: 20000.0}
  - {anchor: [4.0, 3.0, 1.0], attachment: [0.75, 0.10, 0.75], stiffness: 20000.0}
  - {anchor: [4.0, -3.0, 1.0], attachment: [0.75, -0.10, 0.75], stiffness: 20000.0}
  - {anchor: [-4.0, -3.0, 1.0], attachment: [-0.75, -0.10, 0.75], stiffness: 20000.0}
home_pose: [0.0, 0.0, 3.0, 0.0, 0.0, 0.0]
notes:
  geometry: Anchors, attachments, mass, centre of mass and inertia from the references.
  tension_limits: 0 to 200 N as in the CASPR model.
  stiffness: >
    Not published with the geometry. 20 kN/m per cable: a 2.5 mm Dyneema cable (EA about
    100 kN) of about 5 m, the length at the home pose.
references:
  - "A. Pott, H. Mütherich, W. Kraus, V. Schmidt, P. Miermeister, A. Verl: IPAnema: a family of cable-driven parallel robots for industrial applications. Cable-Driven Parallel Robots, Mechanisms and Machine Science 12, Springer 2013, pp. 119-134."
  - "D. Lau, J. Eden, Y. Tan, D. Oetomo: CASPR: a comprehensive cable-robot analysis and simulation platform for the research of cable-driven parallel robots. IROS 2016 (model IPAnema_2)."
