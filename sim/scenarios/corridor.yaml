task: corridor
description: the paper's corridor task with default conditions
params: {}
