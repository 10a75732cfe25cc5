name: paper-planar-winches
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
    winch: {drum_radius: 0.025, gear_ratio: 10.0, inertia: 2.0e-6, viscous: 4.0e-5, coulomb: 0.004,
            torque_max: 0.3, speed_max: 628.0, encoder_counts: 4096}
  - name: cable 2 (lower right)
    anchor: [1.0, 0.0]
    attachment: [0.15, -0.075]
    stiffness: 1000.0
    winch: {drum_radius: 0.025, gear_ratio: 10.0, inertia: 2.0e-6, viscous: 4.0e-5, coulomb: 0.004,
            torque_max: 0.3, speed_max: 628.0, encoder_counts: 4096}
  - name: cable 3 (upper right)
    anchor: [1.0, 1.0]
    attachment: [0.15, 0.075]
    stiffness: 1000.0
    winch: {drum_radius: 0.025, gear_ratio: 10.0, inertia: 2.0e-6, viscous: 4.0e-5, coulomb: 0.004,
            torque_max: 0.3, speed_max: 628.0, encoder_counts: 4096}
  - name: cable 4 (upper left)
    anchor: [0.0, 1.0]
    attachment: [-0.15, 0.075]
    stiffness: 1000.0
    winch: {drum_radius: 0.025, gear_ratio: 10.0, inertia: 2.0e-6, viscous: 4.0e-5, coulomb: 0.004,
            torque_max: 0.3, speed_max: 628.0, encoder_counts: 4096}
home_pose: [0.5, 0.5, 0.0]
notes:
  winches: >
    Not given (the paper says only that four motors actuate the robot). Chosen as a small
    brushless servo of the 60-100 W class with a single-stage planetary gearhead, order of
    magnitude from catalogue data of that class (not one product): rotor inertia about
    1.5e-6 kg m^2, plus the gearhead and the 50 mm aluminium drum reflected through the
    gear, 2e-6 kg m^2 on the motor side (0.32 kg along the cable, J (G/r)^2); peak torque
    0.3 N m, so the drive holds 0.3 x 10 / 0.025 = 120 N, above the 100 N limit (the drive
    does not lower it); 6000 rpm (628 rad/s), 1.57 m/s of cable; viscous 4e-5 N m s/rad
    (6.4 N s/m along the cable) and Coulomb 4 mN m (1.6 N along the cable), the no-load
    losses of such a gearmotor; a 1024-line quadrature encoder (4096 counts per motor turn),
    3.8 um of cable per count. The drum radius and gear ratio put the winch-and-cable mode
    (1000 N/m against 0.32 kg) at about 9 Hz, above the 1.6 Hz of the gains' 10 rad/s.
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
