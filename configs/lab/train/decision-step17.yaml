# Step 17 (session of 2026-12-18): step 16 (TBPTT(25, 25), 1800 sequences per epoch, step 14's data
# and mix, from step 8's shipped checkpoint) plus an auxiliary loss: a linear head on the pooled
# features predicts privileged labels from the recorded poses (`decision-nav sim label`,
# sim.aux_labels; 401k of the 1.26M frames carry one): the elevator door's lateral offset and heading
# on the approach, which steps 9-15 found the features hold little of (linear R^2 0.18) and which the
# expert's yaw rate follows (linear R^2 0.41 on those frames,
# lab/results/decision-step17/label_checks.txt), and the next basket's lateral and
# forward offset in the route tasks, from 4 m out until it is beside the robot's body, in the blind
# spot. Each label is divided by its std, so an auxiliary MSE of 1 is a head that knows nothing;
# weight 0.1 puts it near the command loss (~0.035) once half of the variance is explained. The head
# is not used at run time. One epoch, the same seed and so the same batches as step 16's first epoch
# (runs/step16-ep1), which it is compared with. Run:
#   decision-nav sim label runs/repro-small/data/all-step14
#   OMP_NUM_THREADS=1 torchrun --standalone --nproc-per-node 2 -m stack.cli train --model decision \
#     --data runs/repro-small/data/all-step14 --config configs/lab/train/decision-step17.yaml \
#     --init runs/decision-step8/best --out runs/decision-step17
train:
  epochs: 1
  batch_size: 36
  base_lr: 1.28e-7
  lr_milestones: [0.5]
  seed: 16
  threads: 1
  aux_targets: [door_lateral, door_heading, basket_lateral, basket_forward]
  aux_weight: 0.1
  dataset:
    sequences_per_epoch: 1800
    mode_weights: {go-forward: 0.35, turn-left: 0.175, turn-right: 0.175, take-elevator: 0.3}
    task_weights: {campus: 2.0, elevator: 2.0, blindspot: 6.0, pedestrian: 4.0}
    seq_len: 95
    k1: 25
    k2: 25
