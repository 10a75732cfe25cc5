# Converted from CASPR's KNTU_planar model (BSD-3, see CASPR_LICENSE) by tools/caspr_zoo.py.
name: caspr-kntu-planar
motion: 1R2T
description: The KNTU planar robot as CASPR describes it. A planar rigid body with 4 cables (1R2T) in a horizontal
  plane (Khaje Nasir Toosi University of Technology), from CASPR's KNTU_planar model (cable set 'original').
platform:
  mass: 5.0
  inertia: 0.1
  center_of_mass: [0.0, 0.0]
tension_limits: [0.001, 60.0]
cables:
- name: cable 1
  anchor: [-1.12, -1.05]
  attachment: [-0.15, 0.0]
  stiffness: 8394.687843360934
- name: cable 2
  anchor: [-1.12, 1.05]
  attachment: [-0.15, 0.0]
  stiffness: 8394.687843360934
- name: cable 3
  anchor: [1.12, -1.05]
  attachment: [0.15, 0.0]
  stiffness: 8394.687843360934
- name: cable 4
  anchor: [1.12, 1.05]
  attachment: [0.15, 0.0]
  stiffness: 8394.687843360934
home_pose: [0.0, 0.0, 0.0]
workspace_box:
  lower: [-1.0, -1.0]
  upper: [1.0, 1.0]
notes:
  frames: 'The robot''s coordinates are base axes of the CASPR model: robot x = base x, robot y = base y. The platform
    turns about base z: phi = q3.'
  home_pose: CASPR's q_initial [0.0, 0.0, 0.0], in the cdpr array form.
  workspace_box: 'The positions of CASPR''s q_min / q_max: a box of platform positions (m). CASPR''s rotation bounds
    q3 in [-3.1416, 3.1416] rad are not part of it.'
  mass_properties: mass and com_location (in the plane) from the bodies file; the inertia is Izz about the plane's
    normal through the centre of mass (ref 'com').
  gravity: '-9.81 m/s^2 along base z, CASPR''s gravity, in the robot''s coordinates [0.0, 0.0] (the plane is horizontal:
    no gravity in it).'
  stiffness: 'CASPR''s ideal cables have no stiffness and none was given; chosen so that each cable stretches 0.5
    % of its home-pose length at its largest tension, as a synthetic-fibre or steel rope sized for that load does:
    k_i = force_max_i / (0.005 l_i), with l_i the length at the home pose (at least 0.001 m) and force_max_i at
    least 1 N. Give the real value with load_caspr(..., stiffness=K) or cdpr import-caspr --stiffness K.'
  tension_limits: force_min / force_max of each cable, as in the cables file.
  source: CASPR model KNTU_planar, cable set 'original'
  caspr_model: 'Imported from KNTU_planar_bodies.xml and KNTU_planar_cables.xml: a PLANAR_XY joint, 4 cables of
    kind cable_ideal.'
  licence: 'CASPR''s model files are BSD-3: see CASPR_LICENSE beside this file.'
references:
- 'R. Babaghasabha, M. A. Khosravi, H. D. Taghirad: Adaptive control of KNTU planar cable-driven parallel robot
  with uncertainties in dynamic and kinematic parameters. Cable-Driven Parallel Robots, Mechanisms and Machine Science
  32, Springer 2015, pp. 145-159.'
- 'D. Lau, J. Eden, Y. Tan, D. Oetomo: CASPR: a comprehensive cable-robot analysis and simulation platform for the
  research of cable-driven parallel robots. IEEE/RSJ International Conference on Intelligent Robots and Systems
  (IROS) 2016, pp. 3004-3011. Model files BSD-3, github.com/darwinlau/CASPR.'
- 'CASPR model files: data/model_config/models/SCDM/planar_manipulators/KNTU_planar/KNTU_planar_bodies.xml and KNTU_planar_cables.xml
  (cable set ''original'')'
