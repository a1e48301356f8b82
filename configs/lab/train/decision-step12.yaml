# Step 12 (session of 2026-12-17, fifth): the checkpoints under-steer where a task needs a small
# correction (the blindspot's swerve, the approach onto an elevator door's axis): those frames are few
# and their yaw-rate labels small against the turns, and the model predicts near their mean. This
# step is step 9's first epoch (decision-step9.yaml: the same data, seed and sampled sequences) with
# every frame's loss weighted by 1 + 4 |yaw-rate label| (yaw_emphasis), so a frame steering at
# 0.5 rad/s counts three times a straight one. Run:
#   OMP_NUM_THREADS=1 torchrun --standalone --nproc-per-node 2 -m stack.cli train --model decision \
#     --data runs/repro-small/data/all-step9 --config configs/lab/train/decision-step12.yaml \
#     --init runs/decision-step8/best --out runs/decision-step12
train:
  epochs: 1
  batch_size: 36
  base_lr: 1.28e-7
  lr_milestones: [0.5]
  seed: 9
  threads: 1
  yaw_emphasis: 4.0
  dataset: {sequences_per_epoch: 360, task_weights: {campus: 2.0, elevator: 2.0, blindspot: 6.0, pedestrian: 4.0}, seq_len: 95, k2: 25}
