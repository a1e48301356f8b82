# Lab: the elevator rung of configs/ladder.yaml with 35-step take-elevator windows (issue 23).
#   decision-nav ladder --config configs/lab/ladder-elevator-short.yaml \
#       --out lab/results/ladder-elevator-short --work runs/ladder-elevator-short
# The rung trains take-elevator on 105-step windows (seq_len 35 x elevator_factor 3, TBPTT k1, k2
# x 3): an update costs 3 times a 35-step one, so 55 minutes give about 1000 updates, where the
# pedestrian and blindspot rungs reached their level after 2000-3200. Here elevator_factor 1: the
# same 35-step windows and TBPTT(5, 10) as the other modes, about 3 times the updates in the same
# minutes, at the price of a memory trained over 2.3 s instead of 7 s. Everything else as the
# ladder's rung: the same data seeds and DAgger round, but 40 minutes instead of 55 (the budget
# that fitted the session it ran in; a win here would be a win at 55 too).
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
    budget_minutes: 40
    max_updates: 2400       # 35-step windows: 55-69 updates/min here under DDP
    dagger_rounds: 1
    dagger_episodes: 30
    dagger_seed: 4700
    train:
      dataset: {elevator_factor: 1}
