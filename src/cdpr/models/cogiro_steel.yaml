name: cogiro_steel
description: >
  CoGiRo's geometry and platform (the cogiro model) with a heavy steel wire rope as cable
  (docs/sag.md, "A heavy cable: cogiro_steel"): each cable an elastic catenary of 0.26 kg/m
  and EA 2.9 MN, an 8 mm 6x19 IWRC rope of the kind facade and construction cable robots
  carry. A variant made to show what sag does; CoGiRo itself has light synthetic cables
  (cogiro_sag). Suspended: gravity keeps the cables taut.
motion: 3R3T
gravity: [0.0, 0.0, -9.81]
platform:
  mass: 91.058
  inertia: [[36.598, -0.453, 3.012], [-0.453, 35.982, -1.539], [3.012, -1.539, 25.439]]
  center_of_mass: [-0.034, -0.013, 0.264]
tension_limits: [100.0, 5000.0]
cables:
  - {anchor: [-7.1775, -5.4361, 5.3911], attachment: [0.5032, -0.4928, 0.0], mass_per_length: 0.26, EA: 2900000.0}
  - {anchor: [-7.4594, -5.1504, 5.3999], attachment: [-0.5097, 0.3508, 0.9976], mass_per_length: 0.26, EA: 2900000.0}
  - {anchor: [-7.3911, 5.1940, 5.3976], attachment: [-0.5032, -0.2700, 0.0], mass_per_length: 0.26, EA: 2900000.0}
  - {anchor: [-7.1026, 5.4753, 5.4094], attachment: [0.4960, 0.3561, 0.9996], mass_per_length: 0.26, EA: 2900000.0}
  - {anchor: [7.2398, 5.3759, 5.4093], attachment: [-0.5032, 0.4928, 0.0], mass_per_length: 0.26, EA: 2900000.0}
  - {anchor: [7.5208, 5.0851, 5.4200], attachment: [0.4998, -0.3404, 0.9991], mass_per_length: 0.26, EA: 2900000.0}
  - {anchor: [7.4461, -5.2539, 5.3874], attachment: [0.5021, 0.2750, -0.0007], mass_per_length: 0.26, EA: 2900000.0}
  - {anchor: [7.1608, -5.5342, 5.3973], attachment: [-0.5045, -0.3463, 0.9976], mass_per_length: 0.26, EA: 2900000.0}
home_pose: [0.0, 0.0, 2.0, 0.0, 0.0, 0.0]
notes:
  geometry: "As cogiro and cogiro_sag: anchors, attachments, mass, centre of mass and inertia from the references."
  tension_limits: >
    100 N to 5 kN as in the cogiro model; the rope's breaking force (about 40 kN) allows far
    more, the limits are kept so that only the cable differs from cogiro_sag.
  cable: >
    Chosen, not a published CoGiRo cable: typical catalogue values of an 8 mm 6x19 steel wire
    rope with an independent wire rope core (IWRC), ungalvanised, as tabulated by rope makers
    after EN 12385-4 and in K. Feyrer, Wire Ropes (Springer, 2nd ed. 2015): mass 0.26 kg/m
    (about 0.0040 d^2 kg/m, d in mm); metallic
    section about 29 mm^2 (a fill factor of 0.58 of the 50.3 mm^2 circle); rope modulus about
    100 GPa on that section (new rope, after bedding-in), so EA = 2.9 MN. Weight 2.55 N/m with
    the robot's gravity: a 10 m cable sags about w L^2 / (8 H) = 32 mm at 1 kN and 0.32 m near
    the 100 N lower limit, 24 times cogiro_sag's cable.
  stiffness: "Not given: each cable's stiffness is EA over its length at the home pose (9.2 to 9.8 m: 296 to 315 kN/m)."
references:
  - "M. Gouttefarde, J.-F. Collard, N. Riehl, C. Baradat: Geometry selection of a redundantly actuated cable-suspended parallel robot. IEEE Transactions on Robotics 31(2), 2015, pp. 501-510."
  - "D. Lau, J. Eden, Y. Tan, D. Oetomo: CASPR, IROS 2016 (model CoGiRo)."
  - "K. Feyrer: Wire Ropes: Tension, Endurance, Reliability. Springer, 2nd ed. 2015 (rope mass, metallic section and modulus of 6x19 IWRC ropes)."
  - "EN 12385-4: Steel wire ropes - Safety - Part 4: Stranded ropes for general lifting applications (mass and breaking force tables)."
