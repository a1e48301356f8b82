# Lab: the blindspot rung whose policy is the moving average of its weights (issue 23).
#   decision-nav ladder --config configs/lab/ladder-blindspot-ema.yaml \
#       --out lab/results/ladder-blindspot-ema --work runs/ladder-blindspot-ema
# The ladder's blindspot rung (85 / 93 % after 3800 updates; on twice the episodes 85 / 94 after 3358)
# with `ema_decay: 0.999` (controller.ema): the policy it evaluates and saves is the exponential moving
# average of the trained weights over about the last 1000 updates. The rung ends at 28-40 % of its peak
# learning rate, its curve still rising; the average smooths the last updates' noise without a
# schedule that must guess the machine's speed. Same episodes (copy runs/ladder/blindspot/data/s3000-n0
# and s3500-n0.3 into the work folder's <task>/data/ (e.g. runs/ladder-X/blindspot/data/; symlinks keep the frame caches) to skip their collection), start, budget and cosine.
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
    budget_minutes: 55
    max_updates: 5000
    train: {ema_decay: 0.999}
    dagger_rounds: 0
