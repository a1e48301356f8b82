# Step 13 (session of 2026-12-17, sixth): steps 9-12 fine-tuned step 8 four ways on the elevator's
# situations and none made it centre on a door or swerve around a basket: the corrections are a few
# pixels in the 64 x 64 input. This step changes what the CNN sees: the paper's 112 x 112 (the
# recorded frames' own size). The weights are those of step 8 (every layer is convolutional up to
# the adaptive pooling, so they fit the larger input; objects appear 1.75x larger in pixels, which
# the run has to re-learn). Step 9's first epoch otherwise (the same data, seed, sampled sequences
# and LR), so step 9 epoch 1 (64 x 64) is its control. Run:
#   OMP_NUM_THREADS=1 torchrun --standalone --nproc-per-node 2 -m stack.cli train --model decision \
#     --data runs/repro-small/data/all-step9 --config configs/lab/train/decision-step13.yaml \
#     --init runs/decision-step8/best --out runs/decision-step13
# (the committed run did epoch 1 with epochs: 1, then --resume with epochs: 2; the LR schedule is the
# same either way: the milestone falls after epoch 1.) Result: lab/results/decision-step13/README.md.
model:
  image_size: 112
train:
  epochs: 2
  batch_size: 36
  base_lr: 1.28e-7
  lr_milestones: [0.5]
  seed: 9
  threads: 1
  dataset: {sequences_per_epoch: 360, task_weights: {campus: 2.0, elevator: 2.0, blindspot: 6.0, pedestrian: 4.0}, seq_len: 95, k2: 25}
