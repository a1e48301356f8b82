task: elevator
description: the paper's elevator task with default conditions
params: {}
