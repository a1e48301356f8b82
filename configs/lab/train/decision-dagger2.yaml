# A second HG-DAgger round (session of 2026-12-16, evening), NOT shipped: its campus SR fell from
# 50 to 20 % (lab/results/decision-dagger2/README.md). The shipped checkpoint (configs/train/decision-campus.yaml)
# fine-tuned, warm-started (weights only; a fresh optimizer and schedule), on the shipped one's data
# (the small budget's 160 expert episodes, 90 campus routes, 50 HG-DAgger elevator episodes of the
# medium checkpoint) plus 240 HG-DAgger episodes driven by the shipped checkpoint: 80 elevator,
# 80 blindspot, 50 pedestrian, 30 campus (it drives, the expert takes over when it deviates; the
# expert's labels). 540 episodes, 397k frames. Run (2 DDP processes, 1 thread each; about 5 min per
# epoch on a 2-core machine):
#   OMP_NUM_THREADS=1 torchrun --standalone --nproc-per-node 2 -m stack.cli train --model decision \
#     --data runs/repro-small/data/all-dagger2 --config configs/lab/train/decision-dagger2.yaml \
#     --init controller/checkpoints/decision --out runs/decision-dagger2
# The data commands are in lab/results/decision-dagger2/README.md.
train:
  epochs: 8
  batch_size: 36
  base_lr: 1.6e-6           # x16 the paper's 1e-7: the scale the hyperparameter check chose for decision
  lr_milestones: [0.7, 0.9]   # decays after epochs 6 and 7
  seed: 3
  threads: 1
  dataset: {sequences_per_epoch: 1000}
