# Step 11 (session of 2026-12-17, fifth): steps 9 and 10 trained the whole model on more elevator and
# narrow-hall data; the approach did not centre better, and step 10 lost the pedestrian task, since
# every weight is shared by the modes but the memory cells. This step fine-tunes step 8's best
# checkpoint with only the take-elevator memory cells trainable (controller.partial: the CNN, its
# BatchNorm statistics, the other modes' cells and the shared head frozen, so go-forward and the turns
# compute exactly what step 8 computes), on take-elevator sequences only, for three epochs. Run:
#   OMP_NUM_THREADS=1 torchrun --standalone --nproc-per-node 2 -m stack.cli train --model decision \
#     --data runs/repro-small/data/all-step9 --config configs/lab/train/decision-step11.yaml \
#     --init runs/decision-step8/best --out runs/decision-step11
train:
  epochs: 3
  batch_size: 36
  base_lr: 1.28e-7
  lr_milestones: [0.67]
  seed: 11
  threads: 1
  trainable_modes: [take-elevator]
  dataset:
    sequences_per_epoch: 300
    mode_weights: {take-elevator: 1.0}
    task_weights: {campus: 2.0, elevator: 2.0}
    seq_len: 95
    k2: 25
