# Lab: the elevator rung with an expert that enters on the door's axis (issue 23).
#   decision-nav ladder --config configs/lab/ladder-elevator-axis.yaml \
#       --out lab/results/ladder-elevator-axis --work runs/ladder-elevator-axis
# The rung's failures (results/ladder/elevator, 75 %; lab/results/ladder-elevator-enter-noise, 80 %)
# are learners that reach the door 0.2-0.3 m beside its axis and touch the frame. Their expert,
# entering, pursues a point 0.5 m beyond the cabin's centre, so from beside the axis it too goes
# through the doorway beside it and at an angle (4.5-12.4 cm off after a learner's drift;
# `python lab/results/ladder-elevator-axis/through_doorway.py`),
# and its labels never show a return onto the axis before the door. Here it pursues the point on the
# axis 1 m ahead of its own projection (`door_axis_lookahead_m: 1.0`; 1.5-4.4 cm off at the doorway
# there), waiting and entering. Same episodes' seeds, start, recipe and budget as the rung.
# Result (2026-12-22): SR / CR 65 / 70 % after 781 updates (the rung 75): lab/results/ladder-elevator-axis/.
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
    expert: {door_wait: doorway, door_axis_lookahead_m: 1.0}
    budget_minutes: 60
    max_updates: 1400
    train: {lr_horizon_minutes: 60}
    dagger_rounds: 0
