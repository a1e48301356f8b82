# Lab: the elevator rung of configs/ladder.yaml trained on expert data only (issue 23, item 6).
#   decision-nav ladder --config configs/lab/ladder-elevator-expert-only.yaml \
#       --out lab/results/ladder-elevator-expert-only --work runs/ladder-elevator-expert-only
# The same expert and noise-injected episodes (seeds 4000 and 4500), budget (55 minutes, at most
# 1000 updates of 105-step windows) and recipe as the ladder's rung, which spends the second half
# of its budget on them plus 30 on-policy DAgger episodes; here the whole budget on them alone.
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
  elevator:
    collect:
      - {episodes: 80, seed: 4000}
      - {episodes: 40, seed: 4500, noise: 0.3}
    budget_minutes: 55
    max_updates: 1000
    dagger_rounds: 0
