name: paper-planar
description: >
  Planar 4-cable robot with a rigid plate (1R2T), the robot of Section V of Yu, Lee,
  Tang and Krovi, "Enhanced Trajectory Tracking Control with Active Lower Bounded
  Stiffness Control for Cable Robot" (ICRA 2010). The anchors are the paper's; every
  other number is a choice, with its reason under 'notes'.
motion: 1R2T
platform:
  mass: 1.0
  inertia: 0.00104167
  center_of_mass: [0.0, 0.0]
tension_limits: [1.0, 100.0]
cables:
  - name: cable 1 (lower left)
    anchor: [0.0, 0.0]
    attachment: [-0.05, -0.025]
    stiffness: 200.0
  - name: cable 2 (lower right)
    anchor: [1.0, 0.0]
    attachment: [0.05, -0.025]
    stiffness: 200.0
  - name: cable 3 (upper right)
    anchor: [1.0, 1.0]
    attachment: [0.05, 0.025]
    stiffness: 200.0
  - name: cable 4 (upper left)
    anchor: [0.0, 1.0]
    attachment: [-0.05, 0.025]
    stiffness: 200.0
home_pose: [0.5, 0.5, 0.0]
notes:
  anchors: "Given by the paper: motors at (0,0), (1,0), (1,1) and (0,1) m."
  plate: >
    Not given. A 0.10 m x 0.05 m plate (the size DESIGN.md uses in its example), small
    against the 1 m frame as in the paper's Fig. 4, so the cables do not collide with it
    along the trajectory x = 0.55 m, y = 0.5 ... 0.75 m.
  wiring: >
    Not given. Each cable goes to the plate corner nearest its motor ('straight' wiring),
    which keeps the plate's rotation stiff under tension and gives wrench closure over the
    whole trajectory (checked in tests/test_models.py).
  gravity: >
    Not given. None in the plane: the paper's planar equations (2) have no gravity term and a
    horizontal plate (on an air table, or gravity along the motors' axes) is the reading that
    lets all four cables stay at low tension, as its Fig. 6(c) suggests.
  mass: "Not given. 1 kg, a light aluminium plate with its fittings."
  inertia: "Uniform 1 kg plate of 0.10 m x 0.05 m about its centre: m (a^2 + b^2) / 12."
  stiffness: >
    Not given. 200 N/m per cable: an elastic drive line (cable plus spring or compliant
    winch mount), soft enough that the cables' elasticity and the tension-dependent part of
    the stiffness are of the size of the 50 N/m LBSC bound, as the paper's Figs. 7(d)-9(d)
    require for the bound to be active; with steel cables (10^5 N/m and more) any bound of
    50 N/m would hold without LBSC and the paper's comparison would show nothing.
  tension_limits: >
    Not given. 1 N minimum keeps every cable taut (the paper asks for positive tensions);
    100 N is the rating of a small hobby winch.
