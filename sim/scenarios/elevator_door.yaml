task: elevator
description: the elevator task started close to the door (1.8-2.6 m) and off its axis (up to 0.45 m beside it, 20 degrees off), in halls 2.2-6 m across, with the door opening sooner; the expert's correction onto the axis happens where the door fills the view, the part of the approach the other scenarios record centred; for training data, not a paper condition
params: {corridor_width_m: [2.2, 6.0], start_distance_m: [1.8, 2.6], start_lateral_m: [-0.45, 0.45], start_heading_rad: [-0.35, 0.35], door_open_delay_s: [1.0, 8.0]}
