# Lab: the elevator rung with the expert turning deep in the cabin, take-elevator unmirrored (issue 23).
#   decision-nav ladder --config configs/lab/ladder-elevator-deep-turn.yaml \
#       --out lab/results/ladder-elevator-deep-turn-noflip --work runs/ladder-elevator-deep-turn
# The expert drives on until its centre is within 0.15 m of the cabin's centre before it turns round
# (sim.expert.ExpertConfig.cabin_turn_at_m), so that the turning footprint's corners keep 0.25 m
# from the doorway; turning as soon as it is in, they keep about 0 and 6 of the 20 learners of the
# unmirrored rung swept out through the doorway (lab/results/ladder-elevator-noflip/). The same
# expert was tried on 2026-12-21 (lab/results/ladder-elevator-deep-turn/, 15 %: the learners drove
# on into the back wall without turning) while the flip augmentation still mirrored half of the
# take-elevator sequences, so that the turn's direction was a coin flip to the learner (0 of 15
# turned left; lab notebook section 23). The question: does the margin hold now?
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
    expert: {cabin_turn_at_m: 0.15}
    budget_minutes: 60
    max_updates: 1400
    train: {lr_horizon_minutes: 60}
    dagger_rounds: 0
