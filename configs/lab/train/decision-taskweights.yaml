# A short probe (session of 2026-12-16, evening), not shipped: does weighing blindspot up inside
# go-forward (dataset.task_weights) make its swerves learnable? The shipped checkpoint fine-tuned
# 3 epochs x 1000 sequences on the second HG-DAgger round's data (lab/results/decision-dagger2/README.md),
# blindspot sequences 4x and campus 2x as likely as the others of their mode. Run:
#   OMP_NUM_THREADS=1 torchrun --standalone --nproc-per-node 2 -m stack.cli train --model decision \
#     --data runs/repro-small/data/all-dagger2 --config configs/lab/train/decision-taskweights.yaml \
#     --init controller/checkpoints/decision --out runs/decision-taskweights
train:
  epochs: 3
  batch_size: 36
  base_lr: 1.6e-6
  lr_milestones: [0.7, 0.9]
  seed: 4
  threads: 1
  dataset: {sequences_per_epoch: 1000, task_weights: {blindspot: 4.0, campus: 2.0}}
