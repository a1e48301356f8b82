# Longer training of the default `decision`, warm-started from the small-budget reproduction's
# checkpoint (9 epochs x 300 sequences, under one pass over the data), on the same data.
# Run (2 DDP processes, 1 thread each, on the 2-core machine):
#   torchrun --standalone --nproc-per-node 2 -m stack.cli train --model decision \
#     --data runs/repro-small/data/all --config configs/lab/train/decision-long.yaml \
#     --init runs/repro-small/checkpoints/decision/best --out runs/decision-long
train:
  epochs: 24
  batch_size: 36
  base_lr: 1.6e-6           # x16 the paper's 1e-7: the scale the hyperparameter check chose for decision
  lr_milestones: [0.8, 0.95]
  seed: 1
  threads: 1
  dataset: {sequences_per_epoch: 1000}
