# Step 6 (session of 2026-12-17, second): the demo's robot reaches the COM1 elevator along a corridor
# branch, up to ~0.8 m beside the door's axis and ~15 degrees off facing it, where the `elevator`
# task starts its robot within 0.25 m and 6 degrees; step 5 pressed into the wall beside the door
# in such approaches (SR 25 % on the `elevator_approach` scenario vs 45 % on `elevator`). This step
# fine-tunes step 5 (the shipped checkpoint) on step 5's data plus elevator episodes approached off
# axis (sim/scenarios/elevator_approach.yaml: up to 1 m beside, 20 degrees off): 100 expert, 40
# noisy expert and 80 HG-DAgger episodes driven by step 5. Settings as configs/train/decision-fullworld.yaml, one
# epoch of 240 sequences (the session's time). Run:
#   (the data: the commands in lab/results/decision-step6/README.md)
#   OMP_NUM_THREADS=1 torchrun --standalone --nproc-per-node 2 -m stack.cli train --model decision \
#     --data runs/repro-small/data/all-step6 --config configs/lab/train/decision-step6.yaml \
#     --init controller/checkpoints/decision --out runs/decision-step6
train:
  epochs: 1
  batch_size: 36
  base_lr: 1.28e-7
  lr_milestones: [0.99]
  seed: 6
  threads: 1
  dataset: {sequences_per_epoch: 240, task_weights: {campus: 2.0}, seq_len: 95, k2: 25}
