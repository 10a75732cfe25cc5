# Converted from CASPR's Example_planar_XY model (BSD-3, see CASPR_LICENSE) by tools/caspr_zoo.py.
name: caspr-example-planar-xy
motion: 1R2T
description: CASPR's planar example. A 1R2T platform in a 1 m square with 4 cables, in a horizontal plane (cable
  set 'basic').
platform:
  mass: 10.0
  inertia: 10.0
  center_of_mass: [0.0, 0.0]
tension_limits: [0.01, 1000.0]
cables:
- name: cable 1
  anchor: [0.0, 0.0]
  attachment: [-0.125, 0.0]
  stiffness: 320000.0
- name: cable 2
  anchor: [1.0, 0.0]
  attachment: [0.125, 0.0]
  stiffness: 320000.0
- name: cable 3
  anchor: [1.0, 1.0]
  attachment: [0.125, 0.0]
  stiffness: 320000.0
- name: cable 4
  anchor: [0.0, 1.0]
  attachment: [-0.125, 0.0]
  stiffness: 320000.0
home_pose: [0.5, 0.5, 0.0]
workspace_box:
  lower: [0.0, 0.0]
  upper: [1.0, 1.0]
notes:
  frames: 'The robot''s coordinates are base axes of the CASPR model: robot x = base x, robot y = base y. The platform
    turns about base z: phi = q3.'
  home_pose: CASPR's q_initial [0.5, 0.5, 0.0], in the cdpr array form.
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
  source: CASPR model Example_planar_XY, cable set 'basic'
  caspr_model: 'Imported from Example_planar_XY_bodies.xml and Example_planar_XY_cables.xml: a PLANAR_XY joint,
    4 cables of kind cable_ideal.'
  licence: 'CASPR''s model files are BSD-3: see CASPR_LICENSE beside this file.'
references:
- 'D. Lau, J. Eden, Y. Tan, D. Oetomo: CASPR: a comprehensive cable-robot analysis and simulation platform for the
  research of cable-driven parallel robots. IEEE/RSJ International Conference on Intelligent Robots and Systems
  (IROS) 2016, pp. 3004-3011. Model files BSD-3, github.com/darwinlau/CASPR.'
- 'CASPR model files: data/model_config/models/examples/Example_planar_XY/Example_planar_XY_bodies.xml and Example_planar_XY_cables.xml
  (cable set ''basic'')'
