name: paper-planar
description: >
  Planar 4-cable robot with a rigid plate (1R2T), the robot of Section V of Yu, Lee,
  Tang and Krovi, "Enhanced Trajectory Tracking Control with Active Lower Bounded
  Stiffness Control for Cable Robot" (ICRA 2010). The anchors are the paper's; every
  other number is a choice, with its reason under 'notes'.
motion: 1R2T
platform:
  mass: 1.0
  inertia: 0.009375
  center_of_mass: [0.0, 0.0]
tension_limits: [1.0, 100.0]
cables:
  - name: cable 1 (lower left)
    anchor: [0.0, 0.0]
    attachment: [-0.15, -0.075]
    stiffness: 1000.0
  - name: cable 2 (lower right)
    anchor: [1.0, 0.0]
    attachment: [0.15, -0.075]
    stiffness: 1000.0
  - name: cable 3 (upper right)
    anchor: [1.0, 1.0]
    attachment: [0.15, 0.075]
    stiffness: 1000.0
  - name: cable 4 (upper left)
    anchor: [0.0, 1.0]
    attachment: [-0.15, 0.075]
    stiffness: 1000.0
home_pose: [0.5, 0.5, 0.0]
notes:
  anchors: "Given by the paper: motors at (0,0), (1,0), (1,1) and (0,1) m."
  plate: >
    Not given. A 0.30 m x 0.15 m plate. The LBSC bound of 50 N/m is applied, as in the
    paper, to the smallest eigenvalue of the unweighted stiffness, which for a plate is the
    rotational one (N m/rad); on a plate much smaller than this no tensions within the limits
    reach 50 (0.10 m x 0.05 m tops out near 20 at 100 N), while the paper reports the bound
    met. The plate stays inside the frame along the paper's trajectory (the case files').
  wiring: >
    Not given. Each cable goes to the plate corner nearest its motor ('straight' wiring),
    which keeps the plate's rotation stiff under tension and gives wrench closure over the
    whole trajectory (checked in tests/test_models.py).
  gravity: >
    Not given. None in the plane: the paper's planar equations (2) have no gravity term and a
    horizontal plate (on an air table, or gravity along the motors' axes) is the reading that
    lets all four cables stay at low tension, as its Fig. 6(c) suggests.
  mass: "Not given. 1 kg, a light aluminium plate with its fittings."
  inertia: "Uniform 1 kg plate of 0.30 m x 0.15 m about its centre: m (a^2 + b^2) / 12."
  stiffness: >
    Not given. 1000 N/m per cable: a 1 m polymer cable with a compliant winch mount, stiff
    enough that its elasticity (length-controlled winches) holds the plate to a few mm under
    the paper's 5 N disturbance, soft enough that a cable with 1 N pretension goes slack under
    it -- the effect through which LBSC's higher pretension improves disturbance rejection.
  tension_limits: >
    Not given. 1 N minimum keeps every cable taut (the paper asks for positive tensions);
    100 N is the rating of a small hobby winch.
