# Lab: the elevator rung of configs/ladder.yaml with whole-run take-elevator windows.
#   decision-nav ladder --config configs/lab/ladder-elevator-whole.yaml \
#       --out lab/results/ladder-elevator-whole --work runs/ladder-elevator-whole
# The rung's take-elevator runs last 230 steps (median; p90 258) and the recipe's windows 105
# (seq_len 35 x elevator_factor 3): 96 % of the runs are cut, and their later windows start from
# the zero state, which at run time is the state at the start of the approach. The ladder's rung
# (55 % SR) fails only before entering: it turns away from the door or drives into it.
# Here a window holds the whole run (elevator_seq_len 260), trained in chunks of 105 steps with the
# state carried, so the zero state is only ever the start of the approach. Everything else as the
# ladder's rung: same data seeds, same budget, one DAgger round.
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
    max_updates: 1300       # about 3 chunks a window: 24 updates/min (estimate)
    dagger_rounds: 1
    dagger_episodes: 30
    dagger_seed: 4700
    train:
      dataset: {elevator_seq_len: 260}
