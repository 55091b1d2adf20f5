# Our own map for seed Figure 86 (the seed gives no coordinates): an elongated obstacle
# as a chain of intersecting circles (physical radius 0.3 m, spacing 0.4 m).
schema: 1
name: fig86b
description: "Elongated obstacle along the way (seed Figure 86, our map)"
start: [0.0, 0.0]
goal: [6.0, 1.0]
robot:
  hip_length: 0.3
  margin: 0.05
obstacles:
  - [1.0, 0.5, 0.3]
  - [1.4, 0.5, 0.3]
  - [1.8, 0.5, 0.3]
  - [2.2, 0.5, 0.3]
  - [2.6, 0.5, 0.3]
  - [3.0, 0.5, 0.3]
  - [3.4, 0.5, 0.3]
  - [3.8, 0.5, 0.3]
  - [4.2, 0.5, 0.3]
  - [4.6, 0.5, 0.3]
  - [5.0, 0.5, 0.3]
