# Step 9 (session of 2026-12-17, fourth): step 8 (shipped) has elevator SR 30 % (step 5: 45 %) and the
# demo's failing runs never ride: they touch the walls of the elevator branch or leave the cabin.
# HG-DAgger episodes of the elevator task and the campus_elevator scenario driven by step 8
# (runs/collect9.sh's commands, in lab/results/decision-step9/README.md) show where it goes wrong: it
# leaves the cabin during the turn or before the door closes. The campus map's elevators sit at the
# end of 2.4 m side branches, the elevator task's hall is 6 m across: a new scenario,
# elevator_branch (2.2-3 m), gets 100 expert, 30 noisy and 40 HG-DAgger episodes. This step
# fine-tunes step 8's best checkpoint (its epoch 1) on step 8's data plus those 250 episodes, with
# the elevator task weighted like the campus inside take-elevator. Settings otherwise as step 8. Run:
#   OMP_NUM_THREADS=1 torchrun --standalone --nproc-per-node 2 -m stack.cli train --model decision \
#     --data runs/repro-small/data/all-step9 --config configs/lab/train/decision-step9.yaml \
#     --init runs/decision-step8/best --out runs/decision-step9
train:
  epochs: 2
  batch_size: 36
  base_lr: 1.28e-7
  lr_milestones: [0.5]
  seed: 9
  threads: 1
  dataset: {sequences_per_epoch: 360, task_weights: {campus: 2.0, elevator: 2.0, blindspot: 6.0, pedestrian: 4.0}, seq_len: 95, k2: 25}
