"""The physics: one PyBullet client per `scene.Scene` (wrapped once in `bullet`), the generated
robot (`robot`, URDF under `assets/urdf/`), the followers (`follower`), the physical checker
(`checker`), tracking error (`tracking`), the open-loop run (`simulate`) and GIF video
(`video`). Nothing here is imported by ``import archie_sim.sim``: pybullet loads on first use."""
