task: blindspot
description: a short corridor with 1 basket at 64x64 (fast episodes for the recorder test)
params:
  corridor_length_m: 8
  n_baskets: 1
session:
  camera: {width: 64, height: 64}
