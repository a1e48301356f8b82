# The learnability ladder: `decision-nav ladder --out results/ladder [--tasks blindspot]`.
# Each rung trains the default `decision` on one task alone, from the shipped checkpoint (the
# documented start, controller/checkpoints/decision/README.md), with configs/train/recipe.yaml, for
# at most budget_minutes of training (evaluations for the curve excluded, recorded apart), then
# drives `trials` trials at seeds seed .. seed + trials - 1 (disjoint from every collection seed).
# A rung's optional stop_updates ends its training at that many updates while the learning rate still
# follows max_updates: a rung repeated at the updates it reached on a faster machine (configs/lab/).
start: controller/checkpoints/decision
train_config: configs/train/recipe.yaml
trials: 20
seed: 10000
curve_every: 400            # updates between the learning curve's points
curve_trials: 5             # trials per point, seeds 20000..20004
curve_seed: 20000
workers: 2                  # simulator processes of the collections and the trials
processes: 2                # training ranks (DDP, one core each): 43 updates/min on this machine's two
                            # cores against 30 in one process (lab/2026-12-20-learning-engine.md); a rung
                            # owns the machine while it trains

rungs:
  pedestrian:
    collect:
      - {episodes: 120, seed: 2000}
      - {episodes: 60, seed: 2500, noise: 0.3}
    budget_minutes: 55
    max_updates: 5000       # about 100 updates/min here under DDP on 35-step windows (43 on a slower day)
    dagger_rounds: 0        # expert data only, as blindspot (where one DAgger round halved SR at the same
                            # budget); a DAgger round adds dagger_episodes: 40, dagger_seed: 2700
  blindspot:
    collect:
      - {episodes: 120, seed: 3000}
      - {episodes: 60, seed: 3500, noise: 0.3}
    budget_minutes: 55
    max_updates: 5000
    dagger_rounds: 0        # expert data only: SR 85 % against 45 % with one DAgger round at the same
                            # budget (configs/lab/ladder-blindspot-dagger.yaml, lab notebook section 12)
  elevator:
    collect:
      - {episodes: 80, seed: 4000}
      - {episodes: 40, seed: 4500, noise: 0.3}
    budget_minutes: 60
    max_updates: 1400      # elevator windows are 3 x 35 steps (elevator_factor): 11-22 updates/min on the machines so far
    train: {lr_horizon_minutes: 60}  # the cosine reaches its floor when the minutes run out
    expert: {door_wait: doorway}  # waiting for the door it heads for the doorway, not a point on the axis:
                                  # with the point, 8 of 20 learners hit the frame on the way in (lab
                                  # notebook, sections 25 and 28, on the phantom-door worlds of before
                                  # section 34); take-elevator unmirrored and the deep cabin turn are
                                  # the defaults (sections 23, 25). 100 % on generation-2 worlds (34)
    dagger_rounds: 0       # expert data only since the expert turns round in the cabin always to the
                           # left (sim.expert.ExpertConfig.turn_round_left_rad; lab notebook section 16);
                           # a DAgger round (dagger_episodes: 30, dagger_seed: 4700) reached 50 and, with
                           # expert: {door_wait: doorway}, 60 % (lab notebook, sections 21-22; phantom doors)
  loop:
    collect:
      - {episodes: 40, seed: 5000}
      - {episodes: 20, seed: 5500, noise: 0.3}
    budget_minutes: 20
    max_updates: 1000      # 53 updates/min here under DDP
