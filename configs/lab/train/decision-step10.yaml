# Step 10 (session of 2026-12-17, fourth): step 9 (decision-step9.yaml) added 250 elevator and
# narrow-hall (elevator_branch) episodes, but drew them rarely: of its 720 sampled sequences about 70
# were of the branch, and nothing changed (lab/results/decision-step9/). This step fine-tunes step 8's
# best checkpoint for one epoch on step 9's data with take-elevator half of the sampled sequences
# (the other modes keep their 2:1:1 ratio), so that the branch episodes are drawn about three times
# as often. Settings otherwise as step 9. Run:
#   OMP_NUM_THREADS=1 torchrun --standalone --nproc-per-node 2 -m stack.cli train --model decision \
#     --data runs/repro-small/data/all-step9 --config configs/lab/train/decision-step10.yaml \
#     --init runs/decision-step8/best --out runs/decision-step10
train:
  epochs: 1
  batch_size: 36
  base_lr: 1.28e-7
  lr_milestones: [0.5]
  seed: 10
  threads: 1
  dataset:
    sequences_per_epoch: 300
    mode_weights: {go-forward: 0.25, turn-left: 0.125, turn-right: 0.125, take-elevator: 0.5}
    task_weights: {campus: 2.0, elevator: 2.0, blindspot: 6.0, pedestrian: 4.0}
    seq_len: 95
    k2: 25
