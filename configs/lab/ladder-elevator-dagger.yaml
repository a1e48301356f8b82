# Lab: the elevator rung with one on-policy DAgger round (issue 23, item 6).
#   decision-nav ladder --config configs/lab/ladder-elevator-dagger.yaml \
#       --out lab/results/ladder-elevator-dagger --work runs/ladder-elevator-dagger
# The ladder's elevator rung (65 / 74 % on expert data only: same seeds, start, recipe, budget,
# the expert that turns round in the cabin always to the left) with one DAgger round: after half
# the 60 minutes the learner drives 30 episodes (seeds 4700+) in which the privileged expert labels
# every frame it sees, and the second half trains on the expert's and those episodes together. The
# rung's failures are states the expert never visits (stopped just inside the cabin and turning in
# place there; 0.3 m off the door's axis at the entrance): on-policy labels are what reaches them.
# The rung's own episodes are the same seeds: copy runs/ladder/elevator/data/s4000-n0 and
# s4500-n0.3 into the work folder's elevator/data/ (symlinks keep the frame caches) to skip their collection.
start: controller/checkpoints/decision
train_config: configs/train/recipe.yaml
trials: 20
seed: 10000
curve_every: 400
curve_trials: 5
curve_seed: 20000
workers: 2
processes: 2

rungs:
  elevator:
    collect:
      - {episodes: 80, seed: 4000}
      - {episodes: 40, seed: 4500, noise: 0.3}
    budget_minutes: 60
    max_updates: 1400
    train: {lr_horizon_minutes: 60}
    dagger_rounds: 1
    dagger_episodes: 30
    dagger_seed: 4700
