# Probe (session of 2026-12-17): every fine-tune of the shipped checkpoint so far lost campus SR,
# each with a fresh optimizer at the full learning rate (5.76e-4). The same as decision-elevturn.yaml
# (HG-DAgger round 3: data, seed, task weights) at a tenth of the learning rate, 3 epochs. Run:
#   OMP_NUM_THREADS=1 torchrun --standalone --nproc-per-node 2 -m stack.cli train --model decision \
#     --data runs/repro-small/data/all-elevturn --config configs/lab/train/decision-lowlr.yaml \
#     --init controller/checkpoints/decision --out runs/decision-lowlr
train:
  epochs: 3
  batch_size: 36
  base_lr: 1.6e-7
  lr_milestones: [0.7, 0.9]
  seed: 5
  threads: 1
  dataset: {sequences_per_epoch: 1000, task_weights: {campus: 2.0}}
