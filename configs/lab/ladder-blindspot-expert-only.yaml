# Lab: the blindspot rung of configs/ladder.yaml with no DAgger round (issue 23, item 6).
#   decision-nav ladder --config configs/lab/ladder-blindspot-expert-only.yaml \
#       --out results/ladder-blindspot-expert-only --work runs/ladder-blindspot-expert-only
# The same expert and noise-injected episodes (seeds 3000 and 3500), the same budget (55 minutes,
# at most 5000 updates) and recipe, all of it on expert data: against the ladder's rung, which
# spends half the budget on those episodes, then drives 40 on-policy episodes labelled by the
# expert and trains the other half on all of it.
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
    dagger_rounds: 0
