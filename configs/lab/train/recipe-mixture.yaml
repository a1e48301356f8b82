# The budget recipe with a two-component mixture steering head (lab; docs/controller.md): warm-started
# from a regressing checkpoint, the head's yaw rate becomes both components (configs/lab/ladder-blindspot-mixture.yaml).
base: ../../train/recipe.yaml
model:
  steer_components: 2
