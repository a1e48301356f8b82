# Step 19 (session of 2026-12-18, second): the missing cell of steps 11 and 14. Step 14's data (the
# approach's correction recorded near the door: all-step14) moved the whole model's approach nearer
# the door's axis, but the whole-model fine-tune also changed what the other modes do (pedestrian CR
# 70 -> 40 %, and in the demo 6 of the 12 runs that rode left the cabin and veered into the branch's
# wall). Step 11 trained the take-elevator memory cells alone (controller.partial: go-forward and the
# turns compute exactly what step 8 computes) on step 9's data, which holds no off-axis frame near the
# door. This step trains those cells alone on step 14's data: does the approach improve without
# costing the other modes? Step 11's settings otherwise (take-elevator sequences only, elevator and
# campus weighted 2, its LR), one epoch planned. Run:
#   OMP_NUM_THREADS=1 torchrun --standalone --nproc-per-node 2 -m stack.cli train --model decision \
#     --data runs/repro-small/data/all-step14 --config configs/lab/train/decision-step19.yaml \
#     --init runs/decision-step8/best --out runs/decision-step19
# Result: lab/results/decision-step19/README.md.
train:
  epochs: 1
  batch_size: 36
  base_lr: 1.28e-7
  seed: 19
  threads: 1
  trainable_modes: [take-elevator]
  dataset:
    sequences_per_epoch: 360
    mode_weights: {take-elevator: 1.0}
    task_weights: {campus: 2.0, elevator: 2.0}
    seq_len: 95
    k2: 25
