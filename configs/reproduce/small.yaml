# Reproduction of the paper's Tables I and II, small budget (a few hours on 2 CPU cores).
# Run: decision-nav reproduce --budget small --out runs/repro-small
# Every stage resumes: re-running the command continues where it stopped.

collect:                  # expert demonstrations (sim/collect.py), one dataset per item
  workers: 1
  items:
    - {name: corridor,        task: corridor,   episodes: 40, seed: 0,      noise_rate: 0.0}
    - {name: corridor-noisy,  task: corridor,   episodes: 20, seed: 1000,   noise_rate: 0.3}
    - {name: pedestrian,      task: pedestrian, episodes: 12, seed: 2000,   noise_rate: 0.0}
    - {name: blindspot,       task: blindspot,  episodes: 20, seed: 3000,   noise_rate: 0.0}
    - {name: blindspot-noisy, task: blindspot,  episodes: 10, seed: 3500,   noise_rate: 0.3}
    - {name: elevator,        task: elevator,   episodes: 40, seed: 4000,   noise_rate: 0.0}
    - {name: loop,            task: loop,       episodes: 12, seed: 5000,   noise_rate: 0.0}
    - {name: loop-noisy,      task: loop,       episodes: 6,  seed: 5500,   noise_rate: 0.3}

dagger:                   # HG-DAgger for the elevator, as the paper did: a first `decision` drives,
  task: elevator          # the expert takes over when it deviates; the corrections are recorded
  episodes: 20
  seed: 6000
  warmup_epochs: 4        # epochs of the first `decision` trained on the expert data only

train:
  models: [decision, decision-shared-memory, decision-no-memory, decision-l1, decision-l3, cnn-lstm, mf-cnn, cnn]
  config: default         # controller model config (docs/controller.md)
  epochs: 9
  overrides:              # TrainConfig fields for every model
    threads: 1            # two 1-thread trainings side by side beat one 2-thread one (docs/controller.md, `threads`)
    lr_milestones: [0.7, 0.9]   # with few epochs the paper's 35 %/70 % decays stop learning too early
    dataset: {sequences_per_epoch: 300}
  per_model:              # TrainConfig fields per model (the result of the hyperparameter check)
    cnn: {batch_size: 16}
    mf-cnn: {batch_size: 16}
  hparam_check:           # short runs per model over learning-rate scales; the best scale is used
    epochs: 1             # the paper's LR rule assumes 200 epochs; short budgets need a larger LR
    sequences_per_epoch: 150
    base_lr_scales: [1.0, 4.0, 16.0]

eval:
  trials: 20
  seed: 10000             # trial seeds 10000..10019, disjoint from every collection seed above
  workers: 2
  table1: {tasks: [pedestrian, blindspot, elevator],
           models: [cnn, mf-cnn, cnn-lstm, decision-no-memory, decision-l1, decision-l3, decision, expert]}
  table2: {tasks: [loop], models: [decision-shared-memory, decision, expert]}
  heldout: {tasks: [pedestrian, blindspot, elevator, loop], models: [decision], conditions: [night, unseen-textures]}
