# The shipped `decision` (session of 2026-12-16): the previous shipped checkpoint
# (decision-medium.yaml) fine-tuned, warm-started (weights only; a fresh optimizer and schedule),
# on the small budget's 160 expert episodes plus 90 campus routes (60 clean, 30 with noise
# injection; the bundled map's world, whose junctions continue straight) and 50 HG-DAgger elevator
# episodes (the previous checkpoint drives, the expert takes over when it deviates; the paper's
# correction data for the elevator). Run (2 DDP processes, 1 thread each; about 8 min per epoch
# on a 2-core machine without AMX):
#   OMP_NUM_THREADS=1 torchrun --standalone --nproc-per-node 2 -m stack.cli train --model decision \
#     --data runs/repro-small/data/all-campus --config configs/train/decision-campus.yaml \
#     --init runs/decision-medium/best --out runs/decision-campus
# The data commands are in controller/checkpoints/decision/README.md.
base: decision-medium.yaml
train:
  epochs: 10
  lr_milestones: [0.7, 0.9]   # decays after epochs 7 and 9
  seed: 2
