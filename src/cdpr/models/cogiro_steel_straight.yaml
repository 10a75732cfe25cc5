name: cogiro_steel_straight
description: >
  The straight-cable model of cogiro_steel (docs/sag.md, "The controller with sag"): the same
  geometry, platform, limits and EA, the cables massless and straight, so each cable's
  stiffness is EA over its home length as in cogiro_steel. What a controller that ignores the sag
  believes; the cases run it on the cogiro_steel plant.
motion: 3R3T
gravity: [0.0, 0.0, -9.81]
platform:
  mass: 91.058
  inertia: [[36.598, -0.453, 3.012], [-0.453, 35.982, -1.539], [3.012, -1.539, 25.439]]
  center_of_mass: [-0.034, -0.013, 0.264]
tension_limits: [100.0, 5000.0]
cables:
  - {anchor: [-7.1775, -5.4361, 5.3911], attachment: [0.5032, -0.4928, 0.0], EA: 2900000.0}
  - {anchor: [-7.4594, -5.1504, 5.3999], attachment: [-0.5097, 0.3508, 0.9976], EA: 2900000.0}
  - {anchor: [-7.3911, 5.1940, 5.3976], attachment: [-0.5032, -0.2700, 0.0], EA: 2900000.0}
  - {anchor: [-7.1026, 5.4753, 5.4094], attachment: [0.4960, 0.3561, 0.9996], EA: 2900000.0}
  - {anchor: [7.2398, 5.3759, 5.4093], attachment: [-0.5032, 0.4928, 0.0], EA: 2900000.0}
  - {anchor: [7.5208, 5.0851, 5.4200], attachment: [0.4998, -0.3404, 0.9991], EA: 2900000.0}
  - {anchor: [7.4461, -5.2539, 5.3874], attachment: [0.5021, 0.2750, -0.0007], EA: 2900000.0}
  - {anchor: [7.1608, -5.5342, 5.3973], attachment: [-0.5045, -0.3463, 0.9976], EA: 2900000.0}
home_pose: [0.0, 0.0, 2.0, 0.0, 0.0, 0.0]
notes:
  geometry: "As cogiro_steel (the cogiro model's references)."
  cable: "As cogiro_steel, without mass_per_length: a massless straight cable of the same EA."
references:
  - "M. Gouttefarde, J.-F. Collard, N. Riehl, C. Baradat: Geometry selection of a redundantly actuated cable-suspended parallel robot. IEEE Transactions on Robotics 31(2), 2015, pp. 501-510."
