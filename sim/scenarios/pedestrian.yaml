task: pedestrian
description: the paper's pedestrian task with default conditions
params: {}
