# Lab: the elevator rung with the expert that heads for the doorway while it waits (issue 23).
#   decision-nav ladder --config configs/lab/ladder-elevator-doorway.yaml \
#       --out lab/results/ladder-elevator-doorway --work runs/ladder-elevator-doorway
# The rung of lab/results/ladder-elevator-deep-turn-noflip (55 %: 8 of 20 touched the door frame on
# the way in) with its episodes recorded by the expert whose wait for the door is `door_wait:
# doorway`: it heads for the doorway's centre and stops at the wait line, instead of pursuing a
# point on the axis there. The failing learners reached the wait line 0.05-0.3 m off the axis and
# left it 7-24 degrees off the door, turned away from it. The "point" expert's clean episodes pass
# x = 2 m within 1 cm of the axis (95th percentile), so a learner beside it is where only the 40
# noise-injected episodes go, and those label 64 of their 4738 frames before the door opens with a
# turn in place (lab/results/ladder-elevator-dagger/wait_labels.py). Heading for the doorway, the
# expert's approach spreads across the offsets of the start and always points at the doorway: the
# same cue at every offset (lab notebook section 21). Same seeds, start, recipe, budget; the deep
# cabin turn and unmirrored take-elevator of HEAD's defaults.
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
    expert: {door_wait: doorway}
    budget_minutes: 60
    max_updates: 1400
    train: {lr_horizon_minutes: 60}
    dagger_rounds: 0
