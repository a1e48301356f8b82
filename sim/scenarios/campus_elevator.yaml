task: campus
description: campus routes that end at an elevator's door, for training the turn into an elevator's side branch
params: {destination: elevator}
