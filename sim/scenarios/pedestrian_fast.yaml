task: pedestrian
description: a faster adversary in a narrower corridor
params:
  pedestrian_speed_mps: [1.8, 2.2]
  corridor_width_m: 2.3
