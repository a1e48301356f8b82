# Lab: the blindspot rung trained under bf16 autocast (issue 23).
#   decision-nav ladder --config configs/lab/ladder-blindspot-bf16.yaml \
#       --out lab/results/ladder-blindspot-bf16 --work runs/ladder-blindspot-bf16
# The ladder's blindspot rung (85 / 93 % after 3800 fp32 updates, its curve still rising when the
# minutes ran out) with `bf16: on`: on this AMD EPYC with AVX-512 BF16 (no AMX) bf16 autocast trained
# the recipe's set-up 1.23x faster than fp32, paired (lab/results/ladder-blindspot-ema/bf16_ab.jsonl).
# The question: does it learn as well per update, so that the same minutes buy more SR?
# It trains 60 minutes, the most the issue allows (the rung 55). Same episodes
# (symlink runs/ladder/blindspot/data/s3000-n0 and s3500-n0.3 into the work folder's blindspot/data/
# to skip their collection; the links keep the frame caches), start and cosine.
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
      - {episodes: 120, seed: 3000}
      - {episodes: 60, seed: 3500, noise: 0.3}
    budget_minutes: 60      # the issue's most (the rung: 55); compare per update in losses.csv
    max_updates: 5000
    train: {bf16: "on"}
    dagger_rounds: 0
