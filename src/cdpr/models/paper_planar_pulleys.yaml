name: paper-planar-pulleys
description: >
  The paper's planar 4-cable robot (model paper_planar: Yu, Lee, Tang and Krovi, ICRA 2010,
  Section V) with a swivelling exit pulley at every anchor: each cable comes up or down the
  frame's side from a winch outside the frame and leaves its corner over a wheel of 25 mm
  radius in the plane of motion. Everything else is paper_planar's; the pulleys are a choice,
  with its reason under 'notes'.
motion: 1R2T
platform:
  mass: 1.0
  inertia: 0.009375
  center_of_mass: [0.0, 0.0]
tension_limits: [1.0, 100.0]
cables:
  - name: cable 1 (lower left)
    anchor: [0.0, 0.0]
    attachment: [-0.15, -0.075]
    stiffness: 1000.0
    pulley: {radius: 0.025, axis: [0.0, 1.0]}
  - name: cable 2 (lower right)
    anchor: [1.0, 0.0]
    attachment: [0.15, -0.075]
    stiffness: 1000.0
    pulley: {radius: 0.025, axis: [0.0, 1.0]}
  - name: cable 3 (upper right)
    anchor: [1.0, 1.0]
    attachment: [0.15, 0.075]
    stiffness: 1000.0
    pulley: {radius: 0.025, axis: [0.0, -1.0]}
  - name: cable 4 (upper left)
    anchor: [0.0, 1.0]
    attachment: [-0.15, 0.075]
    stiffness: 1000.0
    pulley: {radius: 0.025, axis: [0.0, -1.0]}
home_pose: [0.5, 0.5, 0.0]
notes:
  pulleys: >
    Not given: the paper places the motors at the corners and says nothing of how the cables
    leave them. Chosen: an exit pulley at every corner, with the anchor (where the cable enters
    the pulley) at the paper's motor position, so that the point-anchor model paper_planar is
    this robot with the pulleys ignored.
  pulley_radius: >
    Chosen, 0.025 m (a 50 mm wheel): no publication gives one for this robot. It is the radius
    of the guide pulleys in WireX's planar model of IPAnema 2 (config/robots/2DIPAnema2.wcrfx,
    attribute 'radius' of every <base>, which WireLib reads as the pulley radius), a usual size
    for a small robot's guide pulleys, and 20 times the diameter of a 2.5 mm cable.
  pulley_axis: >
    Chosen: the cables of the lower corners come up the frame's vertical sides from winches
    below the frame (axis [0, 1]: the way the cable travels as it arrives at the anchor), those
    of the upper corners come down them from winches above it (axis [0, -1]). Each wheel lies
    on the side of its attachment (inside the frame) and wraps its cable by about 40 degrees at
    the home pose; the attachments stay far from the swivel axes (the frame's sides) along the
    paper's trajectory.
  length_offset: "None (0): the cable length is counted from the anchor, as paper_planar's."
  anchors: "Given by the paper: motors at (0,0), (1,0), (1,1) and (0,1) m."
  plate: "As paper_planar: a 0.30 m x 0.15 m plate, 1 kg, its uniform-plate inertia."
  wiring: "As paper_planar: each cable goes to the plate corner nearest its motor."
  gravity: "As paper_planar: none in the plane."
  stiffness: "As paper_planar: 1000 N/m per cable."
  tension_limits: "As paper_planar: 1 N to 100 N."
