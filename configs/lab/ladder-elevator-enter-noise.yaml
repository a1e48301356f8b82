# Lab: the elevator rung with more recoveries in the approach (issue 23).
#   decision-nav ladder --config configs/lab/ladder-elevator-enter-noise.yaml \
#       --out lab/results/ladder-elevator-enter-noise --work runs/ladder-elevator-enter-noise
# The ladder's elevator rung (results/ladder/elevator, 75 %) failed only at the entrance: 4 of 20
# learners reached the door 0.16-0.34 m beside its axis heading away from it, beyond where the clean
# episodes go (|y| at x = 2 m: 95th percentile 9 cm); only its 40 noise-injected episodes, perturbed
# in every phase, show recoveries from there. Here 40 of its 80 clean episodes give way to 40
# perturbed in the approach only (`noise_phases: [enter]`: waiting for the door and entering), so
# 80 of 120 episodes show the way back to the axis. Same start, recipe, budget and expert as the rung.
# Result (2026-12-21): SR / CR 80 / 81 % after 757 updates (the rung 75), inside N = 20's noise:
# lab/results/ladder-elevator-enter-noise/.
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
      - {episodes: 40, seed: 4000}
      - {episodes: 40, seed: 4500, noise: 0.3}
      - {episodes: 40, seed: 4800, noise: 0.3, noise_phases: [enter]}
    expert: {door_wait: doorway}
    budget_minutes: 60
    max_updates: 1400
    train: {lr_horizon_minutes: 60}
    dagger_rounds: 0
