# Step 16 (session of 2026-12-18): the same data and mode mix as step 14, trained with TBPTT(25, 25)
# (each window of 25 steps run once, its loss backpropagated through the window) instead of the exact
# TBPTT(5, 25), which re-runs every step 5 times: 4.9x the training frames/s on this machine
# (results/bench/controller_tbptt.md: 28.7 -> 140.0 frames/s, one thread, batch 36 x 95 steps), spent on 5x the sequences per epoch
# (1800 instead of 360) at the same number of optimizer steps and learning rate (LR = base_lr x BS x k2
# is unchanged). The question: does seeing 5x the data in the same wall time help where the
# fine-tunes of steps 9-15 did not (the elevator approach, the blind-spot swerve)? Run:
#   OMP_NUM_THREADS=1 torchrun --standalone --nproc-per-node 2 -m stack.cli train --model decision \
#     --data runs/repro-small/data/all-step14 --config configs/lab/train/decision-step16.yaml \
#     --init runs/decision-step8/best --out runs/decision-step16
train:
  epochs: 2
  batch_size: 36
  base_lr: 1.28e-7
  lr_milestones: [0.5]
  seed: 16
  threads: 1
  dataset:
    sequences_per_epoch: 1800
    mode_weights: {go-forward: 0.35, turn-left: 0.175, turn-right: 0.175, take-elevator: 0.3}
    task_weights: {campus: 2.0, elevator: 2.0, blindspot: 6.0, pedestrian: 4.0}
    seq_len: 95
    k1: 25
    k2: 25
