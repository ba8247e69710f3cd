# A tiny study for the end-to-end tests: runs in well under a minute.
study: tiny_study
seed: 7
objects:
  lemon_003:
    mesh: resources/objects/lemon_003.obj
    variants: {standard: {mass: 0.10}}
  bottle_047:
    mesh: resources/objects/bottle_047.obj
    variants: {light: {mass: 0.10}, heavy: {mass: 0.35}}
hands:
  barrett:
    sidecar: config/hands/barrett/hand.yaml
    platform: Tombatossals
    objects:
      bottle_047: [light, heavy]
  parallel_jaw:
    sidecar: config/hands/parallel_jaw/hand.yaml
    objects:
      lemon_003: [standard]
object_prep:
  max_stable_poses: 2
  cache_dir: results/.cache/convex
  convex: {threshold: 0.15, max_convex_hull: 8, preprocess_resolution: 20, max_part_vertices: 0}   # parts whole: capped at 64, bottle_047's Barrett trials shifted (4 moved before the grasp) and Table I had too little data
candidates:
  n_accepted: 16
  max_attempts: 1024
simulation:
  executions_per_shard: 64   # 16 candidates x 2 poses x variants x 3 draws: Barrett 3 shards, the jaw 2
  protocol: {hold_seconds: 1.0}
  perturbations:
    pose_noise: {samples: 3}   # one draw per gravity tilt (0, 45, 90)
    min_votes: 2               # tiny: enough rows for every experiment; the default study asks 8
    max_draws: 4
models:
  cv_folds: 3
  beyond_classifiers: [logistic, random_forest]
  logo_classifiers: [tree]
