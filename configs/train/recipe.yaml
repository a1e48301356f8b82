# The budget recipe: what `decision-nav ladder` trains with, and the starting point for any run on a
# CPU machine (docs/controller.md, "Training on two cores").
#   decision-nav train --model decision --data DIR --config configs/train/recipe.yaml \
#       --init controller/checkpoints/decision --out runs/mine --budget-minutes 60 --eval-every 500
# Why these values (measured, results/bench/controller_train.md and lab/results/lr-range/):
# - TBPTT(35, 35): one forward and one backward per 35-step window. Every prediction's gradient
#   reaches back to the window's start (at least as far as exact TBPTT(5, 10) past its first
#   10 steps) at about half the cost per frame of exact TBPTT(5, 10), which re-runs every step twice.
# - batch 8: updates are what is scarce on two cores; 8 sequences x 35 steps = 280 frames an update.
# - cosine rule: peak LR from the range test, 100 warmup updates, decay to 5 % over max_updates.
train:
  epochs: 100000              # the budget (max_updates / budget_minutes) ends the run, not epochs
  batch_size: 8
  lr_rule: cosine
  peak_lr: 1.0e-3
  warmup_updates: 100
  min_lr_ratio: 0.05
  max_updates: 3000
  weight_decay: 5.0e-4
  threads: 1
  save_every: 250
  dataset:
    seq_len: 35
    k1: 35
    k2: 35
    elevator_factor: 3
    sequences_per_epoch: 800  # 100 updates an epoch: a validation loss every 100 updates
