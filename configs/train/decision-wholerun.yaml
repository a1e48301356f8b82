# Probe (sessions of 2026-12-17): every turn run of the training data (announcement to the end
# of the turn) is about 86 steps at 7.5 Hz, and the turn starts about 40 steps into it
# (`decision-nav controller runs DATA`, lab/results/decision-wholerun/runs-seq35.txt). The recipe's
# windows of seq_len = 35 cut all such runs, each window from the zero state, so the window that
# holds the turn's onset starts only about 6 steps (0.8 s) before it: training never sees the turn
# from the state the policy has at run time (reset at the announcement, 40 steps earlier), and its
# gradient cannot reach the frames where a side branch's opening was still in view. Here
# seq_len = 95 keeps 97 % of the turn runs whole (runs-seq95.txt), and k2 = 25 backpropagates
# 3.3 s. 400 sequences per epoch hold about 45k frames (the recipe's 1000 of 35: about 50k).
# Data, seed and task weights as configs/lab/train/decision-lowlr.yaml; the LR is a fifth of the recipe's
# (base_lr x batch x k2 = 1.28e-7 x 36 x 25 = 1.152e-4). Run:
#   OMP_NUM_THREADS=1 torchrun --standalone --nproc-per-node 2 -m stack.cli train --model decision \
#     --data runs/repro-small/data/all-elevturn --config configs/train/decision-wholerun.yaml \
#     --init controller/checkpoints/decision --out runs/decision-wholerun
train:
  epochs: 3
  batch_size: 36
  base_lr: 1.28e-7
  lr_milestones: [0.7, 0.9]
  seed: 5
  threads: 1
  dataset: {sequences_per_epoch: 400, task_weights: {campus: 2.0}, seq_len: 95, k2: 25}
