name: spatial-point
description: Spatial point mass (3T) held by eight cables from the corners of a 1 m cube.
motion: 3T
gravity: [0.0, 0.0, -9.81]
platform:
  mass: 1.0
tension_limits: [1.0, 200.0]
cables:
  - {anchor: [0.0, 0.0, 0.0], stiffness: 1000.0}
  - {anchor: [1.0, 0.0, 0.0], stiffness: 1000.0}
  - {anchor: [1.0, 1.0, 0.0], stiffness: 1000.0}
  - {anchor: [0.0, 1.0, 0.0], stiffness: 1000.0}
  - {anchor: [0.0, 0.0, 1.0], stiffness: 1000.0}
  - {anchor: [1.0, 0.0, 1.0], stiffness: 1000.0}
  - {anchor: [1.0, 1.0, 1.0], stiffness: 1000.0}
  - {anchor: [0.0, 1.0, 1.0], stiffness: 1000.0}
home_pose: [0.5, 0.5, 0.5]
notes:
  purpose: A minimal fully constrained 3T model for tests and the point-mass case study.
  gravity: Along -z, the usual laboratory set-up.
