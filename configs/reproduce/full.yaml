# Reproduction of the paper's Tables I and II, full budget (about a day on 2 CPU cores, or use a GPU).
# Run: decision-nav reproduce --budget full --out runs/repro-full
# Every stage resumes: re-running the command continues where it stopped.

collect:                  # expert demonstrations (sim/collect.py), one dataset per item
  workers: 2
  items:
    - {name: corridor,        task: corridor,   episodes: 160, seed: 0,      noise_rate: 0.0}
    - {name: corridor-noisy,  task: corridor,   episodes: 80, seed: 1000,   noise_rate: 0.3}
    - {name: pedestrian,      task: pedestrian, episodes: 48, seed: 2000,   noise_rate: 0.0}
    - {name: blindspot,       task: blindspot,  episodes: 80, seed: 3000,   noise_rate: 0.0}
    - {name: blindspot-noisy, task: blindspot,  episodes: 40, seed: 3500,   noise_rate: 0.3}
    - {name: elevator,        task: elevator,   episodes: 160, seed: 4000,   noise_rate: 0.0}
    - {name: loop,            task: loop,       episodes: 48, seed: 5000,   noise_rate: 0.0}
    - {name: loop-noisy,      task: loop,       episodes: 24,  seed: 5500,   noise_rate: 0.3}
    # routes in the bundled campus map's world: junctions that continue straight, side branches
    # passed in go-forward (the demo drives this map; the small budget's corridors all dead-end)
    - {name: campus,          task: campus,     episodes: 80, seed: 7000,   noise_rate: 0.0}
    - {name: campus-noisy,    task: campus,     episodes: 40, seed: 7500,   noise_rate: 0.3}

dagger:                   # HG-DAgger for the elevator, as the paper did: a first `decision` drives,
  task: elevator          # the expert takes over when it deviates; the corrections are recorded
  episodes: 80
  seed: 6000
  warmup_epochs: 10        # epochs of the first `decision` trained on the expert data only

train:
  models: [decision, decision-shared-memory, decision-no-memory, decision-l1, decision-l3, cnn-lstm, mf-cnn, cnn]
  config: default         # controller model config (docs/controller.md)
  epochs: 60
  overrides: {}           # TrainConfig fields for every model
  per_model:              # TrainConfig fields per model (the result of the hyperparameter check)
    cnn: {batch_size: 16}
    mf-cnn: {batch_size: 16}
  hparam_check:           # short runs per model over learning-rate scales; the best scale is used
    epochs: 5
    base_lr_scales: [0.5, 1.0, 2.0]

eval:
  trials: 20
  seed: 10000             # trial seeds 10000..10019, disjoint from every collection seed above
  workers: 2
  table1: {tasks: [pedestrian, blindspot, elevator],
           models: [cnn, mf-cnn, cnn-lstm, decision-no-memory, decision-l1, decision-l3, decision, expert]}
  table2: {tasks: [loop], models: [decision-shared-memory, decision, expert]}
  heldout: {tasks: [pedestrian, blindspot, elevator, loop], models: [decision], conditions: [night, unseen-textures]}
