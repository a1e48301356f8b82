task: elevator
description: the elevator task in a narrow hall (2.2-3 m across the door, as the side branches that end at the campus map's elevators), approached slightly off the door's axis; for training data, not a paper condition
params: {corridor_width_m: [2.2, 3.0], start_distance_m: [2.5, 4.5], start_lateral_m: [-0.5, 0.5], start_heading_rad: [-0.2, 0.2]}
