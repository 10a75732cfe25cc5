# Converted from CASPR's Example_point_XZ model (BSD-3, see CASPR_LICENSE) by tools/caspr_zoo.py.
name: caspr-example-point-xz
motion: 2T
description: CASPR's point-mass example in a vertical plane. A 2T point with 3 cables in CASPR's x-z plane (cable
  set '3_cables'; the file also has '4_cables', around another origin).
gravity: [0.0, -9.81]
platform:
  mass: 5.0
tension_limits: [0.001, 100.0]
cables:
- name: cable 1
  anchor: [0.0, 0.0]
  stiffness: 14142.135623730948
- name: cable 2
  anchor: [1.0, 2.0]
  stiffness: 20000.0
- name: cable 3
  anchor: [2.0, 0.0]
  stiffness: 14142.135623730948
home_pose: [1.0, 1.0]
workspace_box:
  lower: [0.0, -2.0]
  upper: [2.0, 2.0]
notes:
  frames: 'The robot''s coordinates are base axes of the CASPR model: robot x = base x, robot y = base z.'
  home_pose: CASPR's q_initial [1.0, 1.0], in the cdpr array form.
  workspace_box: 'The positions of CASPR''s q_min / q_max: a box of platform positions (m).'
  mass_properties: mass from the bodies file; a point mass has no inertia and its centre of mass is its reference
    point (CASPR's inertia and com_location are not used).
  gravity: -9.81 m/s^2 along base z, CASPR's gravity, in the robot's coordinates [0.0, -9.81].
  stiffness: 'CASPR''s ideal cables have no stiffness and none was given; chosen so that each cable stretches 0.5
    % of its home-pose length at its largest tension, as a synthetic-fibre or steel rope sized for that load does:
    k_i = force_max_i / (0.005 l_i), with l_i the length at the home pose (at least 0.001 m) and force_max_i at
    least 1 N. Give the real value with load_caspr(..., stiffness=K) or cdpr import-caspr --stiffness K.'
  tension_limits: force_min / force_max of each cable, as in the cables file.
  source: CASPR model Example_point_XZ, cable set '3_cables'
  caspr_model: 'Imported from Example_point_XZ_bodies.xml and Example_point_XZ_cables.xml: a P_XZ joint, 3 cables
    of kind cable_ideal.'
  licence: 'CASPR''s model files are BSD-3: see CASPR_LICENSE beside this file.'
references:
- 'D. Lau, J. Eden, Y. Tan, D. Oetomo: CASPR: a comprehensive cable-robot analysis and simulation platform for the
  research of cable-driven parallel robots. IEEE/RSJ International Conference on Intelligent Robots and Systems
  (IROS) 2016, pp. 3004-3011. Model files BSD-3, github.com/darwinlau/CASPR.'
- 'CASPR model files: data/model_config/models/examples/Example_point_XZ/Example_point_XZ_bodies.xml and Example_point_XZ_cables.xml
  (cable set ''3_cables'')'
