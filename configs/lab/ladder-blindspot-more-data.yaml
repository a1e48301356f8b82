# Lab: the blindspot rung on twice the episodes (issue 23).
#   decision-nav ladder --config configs/lab/ladder-blindspot-more-data.yaml \
#       --out lab/results/ladder-blindspot-more-data --work runs/ladder-blindspot-more-data
# The ladder's blindspot rung (85 / 93 % after 3800 updates in 55 minutes) saw each of its 3218
# sequences about 9 times, its training loss falling below the validation loss over the last
# 1000 updates. Here 240 clean and 120 noise-injected episodes (the rung's 180 are the first of
# them: copy runs/ladder/blindspot/data/s3000-n0 and s3500-n0.3 into the work folder's <task>/data/ (e.g. runs/ladder-X/blindspot/data/; symlinks keep the frame caches) to
# collect only the rest), 60 minutes, the rung's 5000-update cosine.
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
  blindspot:
    collect:
      - {episodes: 240, seed: 3000}
      - {episodes: 120, seed: 3500, noise: 0.3}
    budget_minutes: 60
    max_updates: 5000
    dagger_rounds: 0
