# Step 17 (session of 2026-12-18): step 16 (TBPTT(25, 25), 1800 sequences per epoch, step 14's data
# and mix, from step 8's shipped checkpoint) plus an auxiliary loss: a linear head on the pooled
# features predicts the elevator door's lateral offset and heading on the approach, privileged labels
# from the recorded poses (`decision-nav sim label`, sim.aux_labels; 247k of the 1.26M frames carry
# them), so that the features must encode where the door's axis is, which steps 9-15 found they hold
# little of (linear R^2 0.18) and which the expert's yaw rate follows (linear R^2 0.39 on the labelled
# frames). The head is not used at run time. Run:
#   decision-nav sim label runs/repro-small/data/all-step14
#   OMP_NUM_THREADS=1 torchrun --standalone --nproc-per-node 2 -m stack.cli train --model decision \
#     --data runs/repro-small/data/all-step14 --config configs/train/decision-step17.yaml \
#     --init runs/decision-step8/best --out runs/decision-step17
train:
  epochs: 2
  batch_size: 36
  base_lr: 1.28e-7
  lr_milestones: [0.5]
  seed: 16
  threads: 1
  aux_targets: [door_lateral, door_heading]
  aux_weight: 2.0
  dataset:
    sequences_per_epoch: 1800
    mode_weights: {go-forward: 0.35, turn-left: 0.175, turn-right: 0.175, take-elevator: 0.3}
    task_weights: {campus: 2.0, elevator: 2.0, blindspot: 6.0, pedestrian: 4.0}
    seq_len: 95
    k1: 25
    k2: 25
