task: loop
description: the paper's loop task with default conditions
params: {}
