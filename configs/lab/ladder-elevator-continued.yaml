# Lab: how the elevator's SR grows with compute past the rung's budget (issue 23).
#   decision-nav ladder --config configs/lab/ladder-elevator-continued.yaml \
#       --out lab/results/ladder-elevator-continued --work runs/ladder-elevator-continued
# Starts from the expert-only elevator rung's weights after its 1000 updates (55 / 61 % SR / CR,
# lab/results/ladder-elevator-expert-only/) and trains the same recipe again (a warm restart of the
# cosine: 100 warmup updates to the 1e-3 peak, decay over max_updates) on the same expert and
# noise-injected episodes, for 60 more minutes: the pair measures SR at about 1000 and 2200 updates.
# The work folder reuses that rung's episodes (copy runs/ladder-elevator-expert-only/elevator/data
# and done/collect-* into it, or let it collect them again: same seeds, same episodes).
start: lab/results/ladder-elevator-expert-only/elevator/checkpoint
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
    budget_minutes: 60
    max_updates: 1200
    dagger_rounds: 0
