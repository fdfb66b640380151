# After Murphy & Newman (ICRA 2008) Fig. 5: the robot drives east along a corridor past a side
# opening, turns a first corner north, a second corner west, and meets a far wall; the side
# room behind the opening must be explored on the way back.
name: paper_corridor
description: corridor with two corners, a side opening and a far wall (paper Fig. 5)
boundary:
  - [0.0, 0.0]
  - [4.4, 0.0]
  - [4.4, -0.2]
  - [3.0, -0.2]
  - [3.0, -3.5]
  - [7.0, -3.5]
  - [7.0, -0.2]
  - [5.6, -0.2]
  - [5.6, 0.0]
  - [12.0, 0.0]
  - [12.0, 9.0]
  - [5.0, 9.0]
  - [5.0, 7.4]
  - [10.4, 7.4]
  - [10.4, 1.6]
  - [0.0, 1.6]
  - [0.0, 0.0]
obstacles: []
start: [1.0, 0.8, 0.0]
