name: cable_break
title: IPAnema 2 (3R3T, 8 cables) holding a pose when cable 5 breaks at t = 1 s, with LBSC
robot: ipanema2
trajectory: {type: line, start: [0.0, -1.0, 2.5, 0.0, 0.0, 0.0], velocity: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]}
initial_pose: [0.0, -1.0, 2.5, 0.0, 0.0, 0.0]
duration: 2.0
control_period: 0.001
metrics_window: [1.0, 2.0]
plant: {type: own, step: 0.0001, winch_mode: length}
controller:
  kp: 100.0
  kd: 20.0
  tension_method: lbsc
  tension_options: {sigma_min: 2000.0, tension_min: 10.0}
events:
  - {time: 1.0, cable: cable 5, kind: cable_break, detected_after: 0.02}
notes:
  purpose: >
    A cable failure. Cable 5 of the robot file (index 4 from 0, the lower one anchored at
    (-4, 3, 1) m) breaks at t = 1 s while the platform holds a pose. The plant drops its
    tension from that step on; the controller is told 20 ms later (see events) and from then
    distributes the wrench over the seven cables left (degree of redundancy 1), which still hold the platform
    here: the run shows the jolt of the break and the recovery.
  pose: >
    (0, -1, 2.5) m, on the side away from the broken cable's anchor: with seven cables the
    region where gravity can be held within the limits is smaller (a quarter of a grid over
    the frame, against four fifths with eight); at the home pose it cannot (cdpr reports that
    run as failed).
  events: >
    cable 5 breaks at 1 s (a cable is named, or given by its index from 0); the controller learns of it 20 ms later (a
    tension monitor's delay, not given by any source: a choice), and meanwhile commands all
    eight cables as before. See cdpr.sim.events for the kinds of event.
  sigma_min: >
    2000 N/m on the unweighted smallest eigenvalue: inactive with eight cables (about
    4800 N/m at the least tensions) and still reachable with seven (about 2600 N/m): the
    report states whether the bound held after the break.
  tension_min: "10 N instead of the model's 0 N: in length mode a cable at 0 N is slack and adds no stiffness."
