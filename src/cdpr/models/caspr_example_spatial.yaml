# Converted from CASPR's Example_spatial model (BSD-3, see CASPR_LICENSE) by tools/caspr_zoo.py.
name: caspr-example-spatial
motion: 3R3T
description: CASPR's spatial example, 8 cables. A 3R3T platform in a 1 m cube (cable set 'basic_8_cables'; the file
  also has 'basic_7_cables', 'alternative_7_cables' and 'cross_8_cables').
gravity: [0.0, 0.0, -9.81]
platform:
  mass: 1.0
  inertia: [[0.0042, 0.0, 0.0], [0.0, 0.0083, 0.0], [0.0, 0.0, 0.0108]]
  center_of_mass: [0.0, 0.0, 0.0]
tension_limits: [5.0, 300.0]
cables:
- name: cable 1
  anchor: [0.0, 0.0, 1.0]
  attachment: [-0.15, -0.1, 0.05]
  stiffness: 86154.97903412857
- name: cable 2
  anchor: [1.0, 0.0, 1.0]
  attachment: [0.15, -0.1, 0.05]
  stiffness: 86154.97903412857
- name: cable 3
  anchor: [1.0, 1.0, 1.0]
  attachment: [0.15, 0.1, 0.05]
  stiffness: 86154.97903412857
- name: cable 4
  anchor: [0.0, 1.0, 1.0]
  attachment: [-0.15, 0.1, 0.05]
  stiffness: 86154.97903412857
- name: cable 5
  anchor: [1.0, 1.0, 0.0]
  attachment: [0.15, 0.1, -0.05]
  stiffness: 86154.97903412857
- name: cable 6
  anchor: [0.0, 1.0, 0.0]
  attachment: [-0.15, 0.1, -0.05]
  stiffness: 86154.97903412857
- name: cable 7
  anchor: [0.0, 0.0, 0.0]
  attachment: [-0.15, -0.1, -0.05]
  stiffness: 86154.97903412857
- name: cable 8
  anchor: [1.0, 0.0, 0.0]
  attachment: [0.15, -0.1, -0.05]
  stiffness: 86154.97903412857
home_pose: [0.5, 0.5, 0.5, 0.0, 0.0, 0.0]
workspace_box:
  lower: [0.0, 0.0, 0.0]
  upper: [1.0, 1.0, 1.0]
notes:
  frames: CASPR's frames as they are; CASPR's Euler angles q4..q6 give R = Rx(q4) Ry(q5) Rz(q6) (platform to base);
    cdpr's array form holds the rotation vector of R.
  home_pose: CASPR's q_initial [0.5, 0.5, 0.5, 0.0, 0.0, 0.0], in the cdpr array form.
  workspace_box: 'The positions of CASPR''s q_min / q_max: a box of platform positions (m). CASPR''s Euler-angle
    bounds q4..q6 from [-1.5, -1.5, -1.5] to [1.5, 1.5, 1.5] rad are not part of it.'
  mass_properties: mass, com_location and inertia (ref 'com', as the 3x3 [[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz,
    Iyz, Izz]] about the centre of mass) from the bodies file.
  gravity: -9.81 m/s^2 along base z, CASPR's gravity.
  stiffness: 'CASPR''s ideal cables have no stiffness and none was given; chosen so that each cable stretches 0.5
    % of its home-pose length at its largest tension, as a synthetic-fibre or steel rope sized for that load does:
    k_i = force_max_i / (0.005 l_i), with l_i the length at the home pose (at least 0.001 m) and force_max_i at
    least 1 N. Give the real value with load_caspr(..., stiffness=K) or cdpr import-caspr --stiffness K.'
  tension_limits: force_min / force_max of each cable, as in the cables file.
  source: CASPR model Example_spatial, cable set 'basic_8_cables'
  caspr_model: 'Imported from Example_spatial_bodies.xml and Example_spatial_cables.xml: a SPATIAL_EULER_XYZ joint,
    8 cables of kind cable_ideal.'
  licence: 'CASPR''s model files are BSD-3: see CASPR_LICENSE beside this file.'
references:
- 'D. Lau, J. Eden, Y. Tan, D. Oetomo: CASPR: a comprehensive cable-robot analysis and simulation platform for the
  research of cable-driven parallel robots. IEEE/RSJ International Conference on Intelligent Robots and Systems
  (IROS) 2016, pp. 3004-3011. Model files BSD-3, github.com/darwinlau/CASPR.'
- 'CASPR model files: data/model_config/models/examples/Example_spatial/Example_spatial_bodies.xml and Example_spatial_cables.xml
  (cable set ''basic_8_cables'')'
