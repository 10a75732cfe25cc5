# Converted from CASPR's CoGiRo model (BSD-3, see CASPR_LICENSE) by tools/caspr_zoo.py.
name: caspr-cogiro
motion: 3R3T
description: 'CoGiRo (LIRMM / Tecnalia) as CASPR describes it. A large suspended spatial robot with 8 cables (3R3T),
  from CASPR''s CoGiRo model (cable set ''original''). Suspended: gravity keeps the cables taut, it is not wrench-closure.'
gravity: [0.0, 0.0, -9.81]
platform:
  mass: 91.058
  inertia: [[36.598, -0.453, 3.012], [-0.453, 35.982, -1.539], [3.012, -1.539, 25.439]]
  center_of_mass: [-0.034, -0.013, 0.264]
tension_limits: [100.0, 5000.0]
cables:
- name: cable 1
  anchor: [-7.1775, -5.4361, 5.3911]
  attachment: [0.5032, -0.4928, 0.0]
  stiffness: 102636.23558815279
- name: cable 2
  anchor: [-7.4594, -5.1504, 5.3999]
  attachment: [-0.5097, 0.3508, 0.9976]
  stiffness: 108893.58971291596
- name: cable 3
  anchor: [-7.3911, 5.194, 5.3976]
  attachment: [-0.5032, -0.27, 0.0]
  stiffness: 106093.91469118676
- name: cable 4
  anchor: [-7.1026, 5.4753, 5.4094]
  attachment: [0.496, 0.3561, 0.9996]
  stiffness: 105554.7475158149
- name: cable 5
  anchor: [7.2398, 5.3759, 5.4093]
  attachment: [-0.5032, 0.4928, 0.0]
  stiffness: 102370.694354927
- name: cable 6
  anchor: [7.5208, 5.0851, 5.42]
  attachment: [0.4998, -0.3404, 0.9991]
  stiffness: 108726.96960184933
- name: cable 7
  anchor: [7.4461, -5.2539, 5.3874]
  attachment: [0.5021, 0.275, -0.0007]
  stiffness: 105253.19119847013
- name: cable 8
  anchor: [7.1608, -5.5342, 5.3973]
  attachment: [-0.5045, -0.3463, 0.9976]
  stiffness: 104581.8632344118
home_pose: [0.0, 0.0, 2.0, 0.0, 0.0, 0.0]
workspace_box:
  lower: [-7.0, -5.0, 0.0]
  upper: [7.0, 5.0, 5.0]
notes:
  frames: CASPR's frames as they are; CASPR's Euler angles q4..q6 give R = Rx(q4) Ry(q5) Rz(q6) (platform to base);
    cdpr's array form holds the rotation vector of R.
  home_pose: CASPR's q_initial [0.0, 0.0, 2.0, 0.0, 0.0, 0.0], in the cdpr array form.
  workspace_box: 'The positions of CASPR''s q_min / q_max: a box of platform positions (m). CASPR''s Euler-angle
    bounds q4..q6 from [-3.1416, -3.1416, -3.1416] to [3.1416, 3.1416, 3.1416] rad are not part of it.'
  mass_properties: mass, com_location and inertia (ref 'com', as the 3x3 [[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz,
    Iyz, Izz]] about the centre of mass) from the bodies file.
  gravity: -9.81 m/s^2 along base z, CASPR's gravity.
  stiffness: 'CASPR''s ideal cables have no stiffness and none was given; chosen so that each cable stretches 0.5
    % of its home-pose length at its largest tension, as a synthetic-fibre or steel rope sized for that load does:
    k_i = force_max_i / (0.005 l_i), with l_i the length at the home pose (at least 0.001 m) and force_max_i at
    least 1 N. Give the real value with load_caspr(..., stiffness=K) or cdpr import-caspr --stiffness K.'
  tension_limits: force_min / force_max of each cable, as in the cables file.
  source: CASPR model CoGiRo, cable set 'original'
  caspr_model: 'Imported from CoGiRo_bodies.xml and CoGiRo_cables.xml: a SPATIAL_EULER_XYZ joint, 8 cables of kind
    cable_ideal.'
  licence: 'CASPR''s model files are BSD-3: see CASPR_LICENSE beside this file.'
references:
- 'M. Gouttefarde, J.-F. Collard, N. Riehl, C. Baradat: Geometry selection of a redundantly actuated cable-suspended
  parallel robot. IEEE Transactions on Robotics 31(2), 2015, pp. 501-510.'
- 'D. Lau, J. Eden, Y. Tan, D. Oetomo: CASPR: a comprehensive cable-robot analysis and simulation platform for the
  research of cable-driven parallel robots. IEEE/RSJ International Conference on Intelligent Robots and Systems
  (IROS) 2016, pp. 3004-3011. Model files BSD-3, github.com/darwinlau/CASPR.'
- 'CASPR model files: data/model_config/models/SCDM/spatial_manipulators/CoGiRo/CoGiRo_bodies.xml and CoGiRo_cables.xml
  (cable set ''original'')'
