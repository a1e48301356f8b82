# The shipped `decision`: the small-budget reproduction's checkpoint (9 epochs x 300 sequences)
# trained on for 12 epochs x 1000 sequences on the same data, warm-started (weights only; a fresh
# optimizer and schedule). configs/lab/train/decision-long.yaml is the same with 24 epochs, which needs about 3 h
# on a 2-core machine without AMX (no bf16 autocast: about 100 training frames/s with 2 DDP
# processes); this 12-epoch schedule fits in 1.7 h. Run (2 DDP processes, 1 thread each):
#   OMP_NUM_THREADS=1 torchrun --standalone --nproc-per-node 2 -m stack.cli train --model decision \
#     --data runs/repro-small/data/all --config configs/train/decision-medium.yaml \
#     --init runs/repro-small/checkpoints/decision/best --out runs/decision-medium
train:
  epochs: 12
  batch_size: 36
  base_lr: 1.6e-6           # x16 the paper's 1e-7: the scale the hyperparameter check chose for decision
  lr_milestones: [0.75, 0.92]   # decays after epochs 9 and 11
  seed: 1
  threads: 1
  dataset: {sequences_per_epoch: 1000}
