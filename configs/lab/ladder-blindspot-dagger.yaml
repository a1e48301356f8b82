# Lab: the blindspot rung of configs/ladder.yaml with one on-policy DAgger round (issue 23, item 6).
#   decision-nav ladder --config configs/lab/ladder-blindspot-dagger.yaml \
#       --out results/ladder-blindspot-dagger --work runs/ladder-blindspot-dagger
# The same expert and noise-injected episodes (seeds 3000 and 3500), the same budget (55 minutes,
# at most 5000 updates) and recipe as the ladder's rung, which trains on them alone; here half the
# budget on them, then 40 on-policy episodes driven by those weights with the expert labelling
# every frame, then the other half on all of it. At N = 20: SR / CR 45 / 85 % here, 85 / 93 % for
# the ladder's expert-only rung (results/ladder-blindspot-dagger/README.md).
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
    dagger_rounds: 1
    dagger_episodes: 40
    dagger_seed: 3700
