# Our own map for seed Figure 86 (the seed gives no coordinates): an elongated obstacle
# as a chain of intersecting circles (physical radius 0.3 m, spacing 0.4 m).
schema: 1
name: fig86a
description: "Elongated obstacle across the way (seed Figure 86, our map)"
start: [0.0, 0.0]
goal: [6.0, 0.0]
robot:
  hip_length: 0.3
  margin: 0.05
obstacles:
  - [3.0, -1.6, 0.3]
  - [3.0, -1.2, 0.3]
  - [3.0, -0.8, 0.3]
  - [3.0, -0.4, 0.3]
  - [3.0, 0.0, 0.3]
  - [3.0, 0.4, 0.3]
  - [3.0, 0.8, 0.3]
  - [3.0, 1.2, 0.3]
  - [3.0, 1.6, 0.3]
