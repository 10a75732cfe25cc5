name: ipanema2-pulleys
description: >
  IPAnema 2 (Fraunhofer IPA, model ipanema2: CASPR's IPAnema_2, cable set 'original') with a
  swivelling exit pulley at every anchor: each cable comes up the frame's post from a winch at
  its foot and leaves the post over a wheel of 25 mm radius that swivels about the vertical.
  Everything else is ipanema2's; the pulleys' radius and axes and where they come from are
  under 'notes'.
motion: 3R3T
gravity: [0.0, 0.0, -9.81]
platform:
  mass: 10.0
  inertia: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
  center_of_mass: [0.0, 0.0, 0.5]
tension_limits: [0.0, 200.0]
cables:
  - {anchor: [-4.0, 3.0, 5.0], attachment: [-0.65, 0.125, 0.25], stiffness: 20000.0,
     pulley: {radius: 0.025, axis: [0.0, 0.0, 1.0]}}
  - {anchor: [4.0, 3.0, 5.0], attachment: [0.65, 0.125, 0.25], stiffness: 20000.0,
     pulley: {radius: 0.025, axis: [0.0, 0.0, 1.0]}}
  - {anchor: [4.0, -3.0, 5.0], attachment: [0.65, -0.125, 0.25], stiffness: 20000.0,
     pulley: {radius: 0.025, axis: [0.0, 0.0, 1.0]}}
  - {anchor: [-4.0, -3.0, 5.0], attachment: [-0.65, -0.125, 0.25], stiffness: 20000.0,
     pulley: {radius: 0.025, axis: [0.0, 0.0, 1.0]}}
  - {anchor: [-4.0, 3.0, 1.0], attachment: [-0.75, 0.10, 0.75], stiffness: 20000.0,
     pulley: {radius: 0.025, axis: [0.0, 0.0, 1.0]}}
  - {anchor: [4.0, 3.0, 1.0], attachment: [0.75, 0.10, 0.75], stiffness: 20000.0,
     pulley: {radius: 0.025, axis: [0.0, 0.0, 1.0]}}
  - {anchor: [4.0, -3.0, 1.0], attachment: [0.75, -0.10, 0.75], stiffness: 20000.0,
     pulley: {radius: 0.025, axis: [0.0, 0.0, 1.0]}}
  - {anchor: [-4.0, -3.0, 1.0], attachment: [-0.75, -0.10, 0.75], stiffness: 20000.0,
     pulley: {radius: 0.025, axis: [0.0, 0.0, 1.0]}}
home_pose: [0.0, 0.0, 3.0, 0.0, 0.0, 0.0]
notes:
  pulley_radius: >
    No publication we could find gives IPAnema 2's pulley radius. WireX, the cable-robot
    software of IPAnema's authors (A. Pott), has two models of IPAnema 2 whose 'radius' on every
    <base> (WireLib, RobotData.cpp: the pulley radius r_pulley; its default 0.1 m) is 0.25 m in
    config/robots/IPAnema2.wcrfx (8 cables, 3R3T, a frame close to this one) and 0.025 m in
    config/robots/2DIPAnema2.wcrfx (4 cables in a plane, the same robot). The two are a factor
    of ten apart (one may be a slip of the decimal point); we take 0.025 m: a 50 mm wheel is 20 times the
    diameter of the 2.5 mm Dyneema cable the stiffness note assumes (WireLib's IPAnema winch is
    'designed for 2.5 mm and 6 mm Dyneema cable'), while a 0.25 m radius would be a 0.5 m wheel.
    The value is therefore a choice informed by WireX, not a published one.
  pulley_axis: >
    [0, 0, 1] for every cable, as in both WireX models of IPAnema 2: their bases have the
    identity orientation, and WireLib's swivel axis is the base frame's z axis (Kinematics.cpp,
    fncPulley), with the wrap angle small for an attachment above the anchor, as here. Read
    physically: every cable comes up its frame post from a winch at the post's foot; the upper
    pulleys (z = 5 m) wrap their cables by about 110 degrees at the home pose, the lower ones
    (z = 1 m) by about 60 degrees.
  length_offset: "None (0): the cable length is counted from the anchor, as ipanema2's."
  geometry: "As ipanema2: anchors, attachments, mass, centre of mass and inertia from the references."
  tension_limits: "As ipanema2: 0 to 200 N as in the CASPR model."
  stiffness: "As ipanema2: 20 kN/m per cable (a 2.5 mm Dyneema cable of about 5 m; not published)."
references:
  - "A. Pott, H. Mütherich, W. Kraus, V. Schmidt, P. Miermeister, A. Verl: IPAnema: a family of cable-driven parallel robots for industrial applications. Cable-Driven Parallel Robots, Mechanisms and Machine Science 12, Springer 2013, pp. 119-134."
  - "D. Lau, J. Eden, Y. Tan, D. Oetomo: CASPR: a comprehensive cable-robot analysis and simulation platform for the research of cable-driven parallel robots. IROS 2016 (model IPAnema_2)."
  - "WireX (A. Pott, WireLib, MIT licence): config/robots/IPAnema2.wcrfx and 2DIPAnema2.wcrfx, the pulley radii and axes of its IPAnema 2 models."
