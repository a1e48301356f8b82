task: blindspot
description: blind-spot baskets at night, fixed colours (a test condition)
params:
  lighting: night
  textures: fixed
