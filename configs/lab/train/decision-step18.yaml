# Step 18 (session of 2026-12-18): step 14's recipe (exact TBPTT(5, 25), 360 sequences per epoch,
# take-elevator 0.3, the same seed and so the same batches as step 14's first epoch) plus step 17's
# auxiliary loss (the door's and the next basket's offsets, weight 0.1), one epoch from step 8, the
# auxiliary head at 30x the rate (step 17's head, at the model's rate, ended its epoch at an auxiliary
# MSE of 0.975: near its random start, so what it sent back into the features was noise):
# step 16 showed that TBPTT(25, 25) with 5x the sequences lost the pedestrian and the demo, so the
# auxiliary loss is tried again on the recipe it would otherwise change least. Run:
#   decision-nav sim label runs/repro-small/data/all-step14
#   OMP_NUM_THREADS=1 torchrun --standalone --nproc-per-node 2 -m stack.cli train --model decision \
#     --data runs/repro-small/data/all-step14 --config configs/lab/train/decision-step18.yaml \
#     --init runs/decision-step8/best --out runs/decision-step18
train:
  epochs: 1
  batch_size: 36
  base_lr: 1.28e-7
  lr_milestones: [0.5]
  seed: 14
  threads: 1
  aux_targets: [door_lateral, door_heading, basket_lateral, basket_forward]
  aux_weight: 0.1
  aux_lr_factor: 30.0
  dataset:
    sequences_per_epoch: 360
    mode_weights: {go-forward: 0.35, turn-left: 0.175, turn-right: 0.175, take-elevator: 0.3}
    task_weights: {campus: 2.0, elevator: 2.0, blindspot: 6.0, pedestrian: 4.0}
    seq_len: 95
    k2: 25
