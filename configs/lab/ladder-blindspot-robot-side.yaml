# Lab: the blindspot rung with an expert that passes a near-centre basket on the robot's side of it
# (issue 23).
#   decision-nav ladder --config configs/lab/ladder-blindspot-robot-side.yaml \
#       --out lab/results/ladder-blindspot-robot-side --work runs/ladder-blindspot-robot-side
# The rung's failures are baskets near the centreline (lab notebook, section 24): 14 of 24 hits
# were passes on the side the expert did not take, where the expert's side (away from the basket)
# is a sub-pixel offset the camera hardly shows, and a learner already on the other side is
# labelled across the basket's front. With `basket_side: robot` a basket within 0.10 m of the
# centreline is passed on the side the robot is on relative to it (both sides keep 0.15 m beyond a
# collision there), so the label follows whatever side a learner has drifted to; the expert's clean
# episodes then drive across no basket's front (0 of 100 passes against 6; lab/results/
# blindspot-robot-side/expert_sides.txt). Same episodes' seeds, start, recipe, updates and schedule
# as the rung: the rung's 55 minutes ended at 3800 of max_updates 5000 on the AVX-512 machine (69
# updates/min); this run stops at those 3800 (stop_updates) on any machine, about 105 minutes on an
# AVX2 one.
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
    expert: {basket_side: robot}
    budget_minutes: 150     # a clock no run reaches: stop_updates ends it
    max_updates: 5000       # the rung's: its learning rate
    stop_updates: 3800      # the updates the rung reached in its 55 minutes
    dagger_rounds: 0
