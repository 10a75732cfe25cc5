name: cogiro_sag
description: >
  CoGiRo with sagging cables (docs/sag.md): the cogiro model's geometry and platform, each
  cable an elastic catenary of 0.011 kg/m and EA 500 kN. CoGiRo (LIRMM / Tecnalia), a large
  suspended spatial robot with 8 cables (3R3T), frame
  about 15 m x 11 m x 6 m. Geometry and mass properties as identified on the prototype and
  modelled in CASPR's CoGiRo model. Suspended: gravity is needed to keep the cables taut,
  so it is not wrench-closure.
motion: 3R3T
gravity: [0.0, 0.0, -9.81]
platform:
  mass: 91.058
  inertia: [[36.598, -0.453, 3.012], [-0.453, 35.982, -1.539], [3.012, -1.539, 25.439]]
  center_of_mass: [-0.034, -0.013, 0.264]
tension_limits: [100.0, 5000.0]
cables:
  - {anchor: [-7.1775, -5.4361, 5.3911], attachment: [0.5032, -0.4928, 0.0], mass_per_length: 0.011, EA: 500000.0}
  - {anchor: [-7.4594, -5.1504, 5.3999], attachment: [-0.5097, 0.3508, 0.9976], mass_per_length: 0.011, EA: 500000.0}
  - {anchor: [-7.3911, 5.1940, 5.3976], attachment: [-0.5032, -0.2700, 0.0], mass_per_length: 0.011, EA: 500000.0}
  - {anchor: [-7.1026, 5.4753, 5.4094], attachment: [0.4960, 0.3561, 0.9996], mass_per_length: 0.011, EA: 500000.0}
  - {anchor: [7.2398, 5.3759, 5.4093], attachment: [-0.5032, 0.4928, 0.0], mass_per_length: 0.011, EA: 500000.0}
  - {anchor: [7.5208, 5.0851, 5.4200], attachment: [0.4998, -0.3404, 0.9991], mass_per_length: 0.011, EA: 500000.0}
  - {anchor: [7.4461, -5.2539, 5.3874], attachment: [0.5021, 0.2750, -0.0007], mass_per_length: 0.011, EA: 500000.0}
  - {anchor: [7.1608, -5.5342, 5.3973], attachment: [-0.5045, -0.3463, 0.9976], mass_per_length: 0.011, EA: 500000.0}
home_pose: [0.0, 0.0, 2.0, 0.0, 0.0, 0.0]
notes:
  geometry: Anchors, attachments, mass, centre of mass and inertia from the references.
  tension_limits: 100 N to 5 kN as in the CASPR model.
  stiffness: >
    Not given: each cable's stiffness is EA over its length at the home pose (9.2 to 9.8 m:
    51 to 54 kN/m), close to the cogiro model's 50 kN/m.
  cable_mass: >
    Not found in the sources at hand (the references give the geometry, not the cable data).
    Chosen as the cogiro model's cable, a 4 mm braided UHMWPE (Dyneema-like) rope:
    mass_per_length 0.011 kg/m (about 0.9 of the solid section pi (2 mm)^2 at 970 kg/m^3),
    EA 500 kN (an effective rope modulus of about 40 GPa on that section). Weight 0.108 N/m
    with the robot's gravity; at 1 kN a 10 m cable sags about w L^2 / (8 H) = 1.3 mm at
    mid-span, and far more near the 100 N lower limit (about 13 mm).
references:
  - "M. Gouttefarde, J.-F. Collard, N. Riehl, C. Baradat: Geometry selection of a redundantly actuated cable-suspended parallel robot. IEEE Transactions on Robotics 31(2), 2015, pp. 501-510."
  - "J. Lamaury, M. Gouttefarde: Control of a large redundantly actuated cable-suspended parallel robot. ICRA 2013."
  - "D. Lau, J. Eden, Y. Tan, D. Oetomo: CASPR, IROS 2016 (model CoGiRo)."
