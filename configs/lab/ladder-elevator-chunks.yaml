# Lab: the elevator rung with three optimizer updates per 105-step window (issue 23).
#   decision-nav ladder --config configs/lab/ladder-elevator-chunks.yaml \
#       --out lab/results/ladder-elevator-chunks --work runs/ladder-elevator-chunks
# The ladder's elevator rung (take-elevator windows of 105 steps, one forward and one backward each:
# about 1000 updates in 60 minutes, 14-22 a minute) trained instead with TBPTT(35, 35) on the same
# 105-step windows (dataset.elevator_factor 1, elevator_seq_len 105): each window is three 35-step
# chunks, the state carried from one to the next (detached), an update after each. The same frames
# a minute, three times the updates; a gradient reaches back 35 steps instead of 105, but the second
# and third chunks start from the state the window built, not from zero (35-step windows from the
# zero state, lab notebook section 15, were tried with the coin-flip expert only). Same episodes,
# start, budget, cosine decayed by the minutes; flips leave take-elevator alone (section 23); the
# expert's default turn deep in the cabin (cabin_turn_at_m 0.15, section 25).
start: controller/checkpoints/decision
train_config: configs/train/recipe.yaml
trials: 20
seed: 10000
curve_every: 800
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
    max_updates: 4200       # 3 x the rung's 1400: the minutes end it (the cosine decays by them)
    train:
      lr_horizon_minutes: 60
      dataset: {elevator_factor: 1, elevator_seq_len: 105}
    dagger_rounds: 0
