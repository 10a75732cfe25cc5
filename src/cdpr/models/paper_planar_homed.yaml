name: paper-planar-homed
description: >
  The point-anchor model of paper_planar_pulleys as a controller would use it after homing:
  paper_planar (Yu, Lee, Tang and Krovi, ICRA 2010, Section V) with each cable's length
  referenced at the home pose, i.e. a length_offset that makes its cable lengths there those of
  the robot with its exit pulleys. The pulleys themselves are not modelled.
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
    length_offset: 0.001361
  - name: cable 2 (lower right)
    anchor: [1.0, 0.0]
    attachment: [0.15, -0.075]
    stiffness: 1000.0
    length_offset: 0.001361
  - name: cable 3 (upper right)
    anchor: [1.0, 1.0]
    attachment: [0.15, 0.075]
    stiffness: 1000.0
    length_offset: 0.001361
  - name: cable 4 (upper left)
    anchor: [0.0, 1.0]
    attachment: [-0.15, 0.075]
    stiffness: 1000.0
    length_offset: 0.001361
home_pose: [0.5, 0.5, 0.0]
notes:
  length_offset: >
    0.001361 m per cable (to 1 um): the cable length of paper_planar_pulleys at the home pose
    minus that of paper_planar there (its wrap r beta plus the free segment, less the straight
    distance from the anchor), what homing the real robot at that pose would give a controller
    that models point anchors (tests/test_models.py recomputes it). It makes the model's lengths
    right at home only: away from it the pulleys' wrap and exit point change with the pose.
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
