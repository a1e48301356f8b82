task: campus
description: corridor driving in the bundled campus map world (one-level routes with turns), for training
params: {}
