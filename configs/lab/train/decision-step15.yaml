# Step 15 (session of 2026-12-18): step 14's data and settings with the default mode mix (take-elevator
# drawn 0.2 of the time, as in step 9, instead of step 14's 0.3). Step 14 centred better on the door
# (elevator_branch SR 15 -> 35 % on 20 seeds; 40 more seeds later did not repeat it) and lost the pedestrian's CR (70 -> 40 %) and half the demo runs (the
# turn out of the branch after the ride); this separates the new data from the heavier take-elevator
# share. Same seed as step 14. Run:
#   OMP_NUM_THREADS=1 torchrun --standalone --nproc-per-node 2 -m stack.cli train --model decision \
#     --data runs/repro-small/data/all-step14 --config configs/lab/train/decision-step15.yaml \
#     --init runs/decision-step8/best --out runs/decision-step15
# Result (not shipped): lab/results/decision-step15/README.md.
train:
  epochs: 2
  batch_size: 36
  base_lr: 1.28e-7
  lr_milestones: [0.5]
  seed: 14
  threads: 1
  dataset:
    sequences_per_epoch: 360
    task_weights: {campus: 2.0, elevator: 2.0, blindspot: 6.0, pedestrian: 4.0}
    seq_len: 95
    k2: 25
