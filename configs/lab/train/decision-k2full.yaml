# Probe (session of 2026-12-17): is the TBPTT horizon what keeps the memory from learning the
# turn into a side branch? On a 2 m corridor the near edge of a 2 m opening leaves the 69-degree
# view about 1.3 m (2-3 s at the expert's 0.45-0.7 m/s) before the expert starts to turn (1.2 m
# before the junction's centre); then only a sliver of it is left at the image's edge. TBPTT(5, 10)
# backpropagates each loss 10 steps (1.3 s at 7.5 Hz).
# Same as decision-elevturn.yaml (HG-DAgger round 3: data, seed, learning rate) except k2 = 35, the
# whole window (about 2.1x the compute per sequence), and 3 epochs instead of 4. The LR rule is
# base_lr x batch_size x k2, so base_lr is 10/35 of round 3's for the same LR (5.76e-4). Run:
#   OMP_NUM_THREADS=1 torchrun --standalone --nproc-per-node 2 -m stack.cli train --model decision \
#     --data runs/repro-small/data/all-elevturn --config configs/lab/train/decision-k2full.yaml \
#     --init controller/checkpoints/decision --out runs/decision-k2full
train:
  epochs: 3
  batch_size: 36
  base_lr: 4.5714286e-7     # 1.6e-6 x 10 / 35
  lr_milestones: [0.7, 0.9]
  seed: 5
  threads: 1
  dataset: {sequences_per_epoch: 1000, task_weights: {campus: 2.0}, k2: 35}
