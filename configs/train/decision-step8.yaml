# Step 8 (session of 2026-12-17, third): after step 7 (decision-step7.yaml) blindspot was still at
# SR 0 / CR 2 % (results/decision-step7/default/): the model did not swerve at all, also where the basket was near.
# The route expert began its swerve 4.8 m before a basket, where the basket is 2-3 px wide in the
# 64 x 64 input (night: barely there), so the demonstrated swerves had almost no visible cause. The
# expert now swerves from 3.2 m (sim.expert.ExpertConfig.swerve_start_m; 4.6 px). This step
# fine-tunes step 7's best checkpoint (its epoch 1) on step 5's data without the blindspot and
# corridor episodes of the old swerve, plus step 7's pedestrian episodes and blindspot and corridor
# re-recorded with the new swerve (runs/collect8.sh's commands, in results/decision-step7/README.md).
# Settings as step 7. Run:
#   OMP_NUM_THREADS=1 torchrun --standalone --nproc-per-node 2 -m stack.cli train --model decision \
#     --data runs/repro-small/data/all-step8 --config configs/train/decision-step8.yaml \
#     --init runs/decision-step7/best --out runs/decision-step8
base: decision-step7.yaml
train:
  epochs: 2
  lr_milestones: [0.5]
  seed: 8
  dataset: {sequences_per_epoch: 360, task_weights: {blindspot: 6.0}}
