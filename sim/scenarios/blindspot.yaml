task: blindspot
description: the paper's blindspot task with default conditions
params: {}
