# HG-DAgger fine-tuning of the shipped `decision`: the longer-trained checkpoint (decision-long.yaml)
# drove the pedestrian, blindspot, elevator and loop tasks while the simulator's expert took over
# whenever it deviated (sim.collect.DeviationTakeover); every frame is labelled with the expert's
# command. Fine-tuned on the expert data plus those corrections. Run: see
# controller/checkpoints/decision/README.md.
train:
  epochs: 8
  batch_size: 36
  base_lr: 4.0e-7           # x4 the paper's 1e-7: a lower start than the long run, which it continues
  lr_milestones: [0.5, 0.85]
  seed: 2
  threads: 1
  dataset: {sequences_per_epoch: 1000}
