# Lab: the elevator rung with an expert that turns on its way into the cabin (issue 23).
#   decision-nav ladder --config configs/lab/ladder-elevator-creep.yaml \
#       --out lab/results/ladder-elevator-creep --work runs/ladder-elevator-creep
# The ladder's elevator rung (same seeds, start, recipe, budget) with its episodes recorded by an
# expert with `cabin_creep_to_m: 0.2`: through the first quarter of its turn round it keeps the
# entering speed law until its centre is within 0.2 m of the cabin's centre. Turning in place, its
# label stepped from about 0.37 m/s to 0 at the switch into the turn, a switch the camera does not
# show; 3 of the rung's 20 learners braked early, turned just inside and swept out through the
# doorway (65 % SR). With the creep the label runs on continuously and the expert's sweep keeps
# 6 cm from the doorway instead of 1.3 (tests/sim/test_sim_expert.py).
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
    expert: {cabin_creep_to_m: 0.2}
    budget_minutes: 60
    max_updates: 1400
    train: {lr_horizon_minutes: 60}
    dagger_rounds: 0
