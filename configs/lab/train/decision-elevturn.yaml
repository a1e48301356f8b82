# HG-DAgger round 3 (session of 2026-12-17), for the demo's missed turn into the elevator branch:
# the shipped checkpoint fine-tuned, warm-started, on its own training data (all-campus, the
# commands in controller/checkpoints/decision/README.md) plus the second round's 30 campus routes
# and 120 `campus_elevator` routes that the shipped checkpoint drove with the expert taking over
# (`decision-nav dagger --scenario campus_elevator`, seeds 30000-30029, 30500-30529, 31000-31029,
# 31500-31529). Campus sequences are 2x as likely as the others of their mode, which held the
# campus share in the task_weights probe. Run (2 DDP processes, 1 thread each):
#   OMP_NUM_THREADS=1 torchrun --standalone --nproc-per-node 2 -m stack.cli train --model decision \
#     --data runs/repro-small/data/all-elevturn --config configs/lab/train/decision-elevturn.yaml \
#     --init controller/checkpoints/decision --out runs/decision-elevturn
train:
  epochs: 4
  batch_size: 36
  base_lr: 1.6e-6
  lr_milestones: [0.7, 0.9]
  seed: 5
  threads: 1
  dataset: {sequences_per_epoch: 1000, task_weights: {campus: 2.0}}
