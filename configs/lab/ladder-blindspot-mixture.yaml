# Lab: the blindspot rung with a mixture steering head that commits to a swerve (issue 23).
#   decision-nav ladder --config configs/lab/ladder-blindspot-mixture.yaml \
#       --out lab/results/ladder-blindspot-mixture --work runs/ladder-blindspot-mixture
# The rung's failures are baskets near the centreline (lab notebook, section 24): there the frames
# hardly show which way the expert swerved, and a regressor predicts the mean of the two swerves,
# no swerve, until it is too late. A two-component mixture (model steer_components: 2) learns both
# and drives the likelier (tested in small in tests/controller/test_controller_mixture.py). Same
# episodes, start, updates, schedule and expert as the rung; the head starts as the start's regressing head.
# The rung's 3800 updates came from the AVX-512 machine (69 updates/min, its 55 minutes ending at
# 3800 of max_updates 5000); this run stops at those 3800 with the same schedule (stop_updates), on
# any machine: about 105 minutes on an AVX2 one (about 36 updates/min).
start: controller/checkpoints/decision
train_config: configs/lab/train/recipe-mixture.yaml
trials: 20
seed: 10000
curve_every: 400
curve_trials: 5
curve_seed: 20000
workers: 2
processes: 2

rungs:
  blindspot:
    collect:
      - {episodes: 120, seed: 3000}
      - {episodes: 60, seed: 3500, noise: 0.3}
    budget_minutes: 150     # a clock no run reaches: stop_updates ends it
    max_updates: 5000       # the rung's: its learning rate
    stop_updates: 3800      # the updates the rung reached in its 55 minutes
    dagger_rounds: 0
