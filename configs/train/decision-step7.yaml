# Step 7 (session of 2026-12-17, third): the partial-observability tasks were a small part of what
# training drew: in step 5's mix blindspot was 2.9 % of the sampled sequences and pedestrian 1.9 %
# (lab/results/decision-fullworld/train/data_mix.json; 20 + 10 and 12 episodes recorded), and every
# checkpoint had SR 0 on both. This step fine-tunes step 5 (the shipped checkpoint) on step 5's data
# plus 160 + 40 noisy blindspot and 80 + 24 noisy pedestrian expert episodes and 40 + 24 HG-DAgger
# episodes driven by step 5 (runs/collect7.sh's commands, in results/decision-step7/README.md), with
# both tasks weighted up inside go-forward so that each is about a sixth of the sampled sequences.
# Settings otherwise as decision-fullworld.yaml (step 5). Run:
#   OMP_NUM_THREADS=1 torchrun --standalone --nproc-per-node 2 -m stack.cli train --model decision \
#     --data runs/repro-small/data/all-step7 --config configs/train/decision-step7.yaml \
#     --init controller/checkpoints/decision --out runs/decision-step7
base: decision-fullworld.yaml
train:
  epochs: 3
  lr_milestones: [0.67]
  seed: 7
  dataset: {task_weights: {blindspot: 4.0, pedestrian: 4.0}}
