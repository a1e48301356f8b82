# Step 14 (session of 2026-12-18): steps 9-13 showed that the recorded elevator approaches hold no
# frame near the door that is off its axis (the expert centres within the first 2 m: 0 of 7161 frames
# 0.6-2.5 m before the door more than 0.15 m off it), so the model never saw the state it fails in
# (arriving 0.2-0.5 m beside the axis) with the expert's correction. New data: the elevator_door
# scenario (started 1.8-2.6 m from the door, up to 0.45 m beside its axis, halls 2.2-6 m) and
# elevator_branch, both with noise bursts on the approach only (--noise 1.0 --noise-phases enter;
# the commands are in lab/results/decision-step14/README.md), plus the 400 expert
# elevator_branch episodes of step 13's probes. Fine-tunes step 8's best checkpoint (shipped) at 64 x 64
# on step 9's data plus those 1200 episodes, take-elevator drawn 0.3 of the time (default 0.2; step
# 10's 0.5 cost pedestrian CR). Settings otherwise as step 9. Run:
#   OMP_NUM_THREADS=1 torchrun --standalone --nproc-per-node 2 -m stack.cli train --model decision \
#     --data runs/repro-small/data/all-step14 --config configs/lab/train/decision-step14.yaml \
#     --init runs/decision-step8/best --out runs/decision-step14
# Result (not shipped): lab/results/decision-step14/README.md.
train:
  epochs: 2
  batch_size: 36
  base_lr: 1.28e-7
  lr_milestones: [0.5]
  seed: 14
  threads: 1
  dataset:
    sequences_per_epoch: 360
    mode_weights: {go-forward: 0.35, turn-left: 0.175, turn-right: 0.175, take-elevator: 0.3}
    task_weights: {campus: 2.0, elevator: 2.0, blindspot: 6.0, pedestrian: 4.0}
    seq_len: 95
    k2: 25
