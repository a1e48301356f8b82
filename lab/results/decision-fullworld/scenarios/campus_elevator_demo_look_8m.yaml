task: campus
description: campus_elevator in the old 8 m crop with the demo's look (the simulator's fixed materials, no doors or posters, day light without jitter)
params: {destination: elevator, margin_m: 8.0, textures: fixed, doors: 0, posters: 0, lighting: day, light_jitter: 0.0}
