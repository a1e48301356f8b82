# Step 5 (session of 2026-12-17): the `campus` task cropped its map world 8 m around the route, and
# the crop closes every corridor it cuts with a wall. Past a route's last junction that wall is a
# dead end a few metres ahead, which the building does not have; step 4 (decision-wholerun.yaml)
# learned to turn where it was and drove past the same junction in the uncropped world of
# `decision-nav demo` (campus_elevator SR 80 % with the 8 m crop, 35 % with 60 m). The task now
# keeps 60 m (sim/tasks/campus.py). This step fine-tunes step 4 on the same recipe with the campus
# parts of its data re-collected in the new worlds: 90 campus routes (seeds 7000, 7500 noisy) and
# HG-DAgger driven by step 4's checkpoint (120 campus_elevator, 30 campus, 50 elevator episodes);
# the expert data of the small budget are unchanged. Settings as decision-wholerun.yaml, but one
# epoch: the run was started for 3 and stopped after the first for the session's time (the LR
# decays only after epoch 2 of 3, so epoch 1 ran at the base LR, as `epochs: 1` with the milestone
# at the end does). Run:
#   (the data: the commands in lab/results/decision-fullworld/README.md)
#   OMP_NUM_THREADS=1 torchrun --standalone --nproc-per-node 2 -m stack.cli train --model decision \
#     --data runs/repro-small/data/all-fullworld --config configs/train/decision-fullworld.yaml \
#     --init controller/checkpoints/decision --out runs/decision-fullworld
base: decision-wholerun.yaml
train:
  epochs: 1
  lr_milestones: [0.99]
