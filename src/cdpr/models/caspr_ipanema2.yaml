# Converted from CASPR's IPAnema_2 model (BSD-3, see CASPR_LICENSE) by tools/caspr_zoo.py.
name: caspr-ipanema2
motion: 3R3T
description: IPAnema 2 (Fraunhofer IPA) as CASPR describes it. A fully constrained spatial robot with 8 cables (3R3T),
  from CASPR's IPAnema_2 model (cable set 'original'). The hand-written model 'ipanema2' has the same geometry with
  a stiffness chosen for a Dyneema cable.
gravity: [0.0, 0.0, -9.81]
platform:
  mass: 10.0
  inertia: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
  center_of_mass: [0.0, 0.0, 0.5]
tension_limits: [0.0, 200.0]
cables:
- name: cable 1
  anchor: [-4.0, 3.0, 5.0]
  attachment: [-0.65, 0.125, 0.25]
  stiffness: 8423.269573207872
- name: cable 2
  anchor: [4.0, 3.0, 5.0]
  attachment: [0.65, 0.125, 0.25]
  stiffness: 8423.269573207872
- name: cable 3
  anchor: [4.0, -3.0, 5.0]
  attachment: [0.65, -0.125, 0.25]
  stiffness: 8423.269573207872
- name: cable 4
  anchor: [-4.0, -3.0, 5.0]
  attachment: [-0.65, -0.125, 0.25]
  stiffness: 8423.269573207872
- name: cable 5
  anchor: [-4.0, 3.0, 1.0]
  attachment: [-0.75, 0.1, 0.75]
  stiffness: 7765.160654646032
- name: cable 6
  anchor: [4.0, 3.0, 1.0]
  attachment: [0.75, 0.1, 0.75]
  stiffness: 7765.160654646032
- name: cable 7
  anchor: [4.0, -3.0, 1.0]
  attachment: [0.75, -0.1, 0.75]
  stiffness: 7765.160654646032
- name: cable 8
  anchor: [-4.0, -3.0, 1.0]
  attachment: [-0.75, -0.1, 0.75]
  stiffness: 7765.160654646032
home_pose: [0.0, 0.0, 3.0, 0.0, 0.0, 0.0]
workspace_box:
  lower: [-4.0, -3.5, 0.0]
  upper: [4.0, 3.5, 5.5]
notes:
  frames: CASPR's frames as they are; CASPR's Euler angles q4..q6 give R = Rx(q4) Ry(q5) Rz(q6) (platform to base);
    cdpr's array form holds the rotation vector of R.
  home_pose: CASPR's q_initial [0.0, 0.0, 3.0, 0.0, 0.0, 0.0], in the cdpr array form.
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
  source: CASPR model IPAnema_2, cable set 'original'
  caspr_model: 'Imported from IPAnema_2_bodies.xml and IPAnema_2_cables.xml: a SPATIAL_EULER_XYZ joint, 8 cables
    of kind cable_ideal.'
  licence: 'CASPR''s model files are BSD-3: see CASPR_LICENSE beside this file.'
references:
- 'A. Pott, H. Mütherich, W. Kraus, V. Schmidt, P. Miermeister, A. Verl: IPAnema: a family of cable-driven parallel
  robots for industrial applications. Cable-Driven Parallel Robots, Mechanisms and Machine Science 12, Springer
  2013, pp. 119-134.'
- 'D. Lau, J. Eden, Y. Tan, D. Oetomo: CASPR: a comprehensive cable-robot analysis and simulation platform for the
  research of cable-driven parallel robots. IEEE/RSJ International Conference on Intelligent Robots and Systems
  (IROS) 2016, pp. 3004-3011. Model files BSD-3, github.com/darwinlau/CASPR.'
- 'CASPR model files: data/model_config/models/SCDM/spatial_manipulators/IPAnema_2/IPAnema_2_bodies.xml and IPAnema_2_cables.xml
  (cable set ''original'')'
