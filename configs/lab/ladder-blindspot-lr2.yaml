# Lab: the blindspot rung at twice the recipe's peak learning rate (issue 23).
#   decision-nav ladder --config configs/lab/ladder-blindspot-lr2.yaml \
#       --out lab/results/ladder-blindspot-lr2 --work runs/ladder-blindspot-lr2
# The ladder's blindspot rung (85 / 93 % after 3800 updates, its curve still rising when the
# minutes ran out) with peak_lr 2e-3 instead of the recipe's 1e-3. The LR range test on the rung's
# episodes (lab/results/lr-range/decision-blindspot) has its smoothed loss lowest at 4.4e-3 and
# flat from 3e-4 to 5e-3, so 2e-3 is still inside the valley. The question: does a run short of
# updates learn more from each at the higher rate? Same episodes, start, budget and cosine horizon.
start: controller/checkpoints/decision
train_config: configs/train/recipe.yaml
trials: 20
seed: 10000
curve_every: 800            # 400 in the rung: fewer curve trials, to end within the session
curve_trials: 5
curve_seed: 20000
workers: 2
processes: 2

rungs:
  blindspot:
    collect:
      - {episodes: 120, seed: 3000}
      - {episodes: 60, seed: 3500, noise: 0.3}
    budget_minutes: 55      # the rung's
    max_updates: 5000
    train: {peak_lr: 2.0e-3}
    dagger_rounds: 0
