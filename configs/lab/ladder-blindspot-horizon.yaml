# Lab: the blindspot rung with its cosine decayed by the rung's minutes (issue 23).
#   decision-nav ladder --config configs/lab/ladder-blindspot-horizon.yaml \
#       --out lab/results/ladder-blindspot-horizon --work runs/ladder-blindspot-horizon
# The ladder's blindspot rung (same episodes, seeds, start and recipe) with a budget of 60 minutes
# and `lr_horizon_minutes: 60`: the LR reaches its floor when the minutes run out, where the rung's
# 5000-update horizon left it at 14 % of its peak after the 3800 updates that 55 minutes gave
# (85 / 93 % SR / CR). The work folder can reuse the rung's episodes (copy runs/ladder/blindspot/data
# and done/collect-* into it), or collect them again (same seeds, same episodes).
start: controller/checkpoints/decision
train_config: configs/train/recipe.yaml
trials: 20
seed: 10000
curve_every: 400
curve_trials: 5
curve_seed: 20000
workers: 2
processes: 2

rungs:
  blindspot:
    collect:
      - {episodes: 120, seed: 3000}
      - {episodes: 60, seed: 3500, noise: 0.3}
    budget_minutes: 60
    max_updates: 5000
    dagger_rounds: 0
    train: {lr_horizon_minutes: 60}
