# Obstacle centres and goal from the seed (section 6.3.2); radius 0.5 m for every obstacle.
schema: 1
name: fig89
description: "Fifth test case (seed Figure 89)"
start: [0.0, 0.0]
goal: [4.0, 4.0]
robot:
  hip_length: 0.3
  margin: 0.05
obstacles:
  - [1.0, 1.0, 0.5]
  - [1.0, 1.5, 0.5]
  - [1.0, 2.0, 0.5]
  - [0.0, 3.0, 0.5]
  - [2.0, 2.0, 0.5]
  - [2.0, 3.0, 0.5]
  - [4.0, 2.0, 0.5]
