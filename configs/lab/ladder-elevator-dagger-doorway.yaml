# Lab: the elevator rung with one DAgger round, its expert waiting for the door facing the doorway (issue 23).
#   decision-nav ladder --config configs/lab/ladder-elevator-dagger-doorway.yaml \
#       --out lab/results/ladder-elevator-dagger-doorway --work runs/ladder-elevator-dagger-doorway
# configs/lab/ladder-elevator-dagger.yaml (50 / 56 %: the DAgger round taught the turn in the cabin,
# nobody swept out, but 5 learners turned away 2 m before the door) with `expert: {door_wait: doorway}`
# for the recorded episodes and the DAgger labels. The DAgger learners reached the wait point 0.1-0.3 m
# off the axis and the expert, pursuing that point, labelled 618 frames of its 30 episodes a spin in
# place (|yaw rate| 1, speed 0; none in the 80 clean episodes, 64 in the 40 noise-injected ones);
# heading for the doorway's centre instead, its wait labels stay below 0.5 rad/s
# (tests/sim/test_sim_expert.py). The episodes are re-recorded with that expert (same seeds).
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
    dagger_rounds: 1
    dagger_episodes: 30
    dagger_seed: 4700
