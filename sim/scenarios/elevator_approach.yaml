task: elevator
description: the elevator task approached off the door's axis (up to 1 m beside it, 20 degrees off), as a robot arriving along a corridor branch does; for training data, not a paper condition
params: {start_lateral_m: [-1.0, 1.0], start_heading_rad: [-0.35, 0.35]}
