name: planar-point
description: Planar point mass (2T) held by four cables from the corners of a 1 m square frame.
motion: 2T
platform:
  mass: 0.5
tension_limits: [1.0, 100.0]
cables:
  - {anchor: [0.0, 0.0], stiffness: 500.0}
  - {anchor: [1.0, 0.0], stiffness: 500.0}
  - {anchor: [1.0, 1.0], stiffness: 500.0}
  - {anchor: [0.0, 1.0], stiffness: 500.0}
home_pose: [0.5, 0.5]
notes:
  purpose: A minimal 2T model for tests, teaching and the point-mass case study.
  stiffness: 500 N/m per cable, an elastic drive line of a small laboratory robot.
