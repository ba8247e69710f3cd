# The paper's study ("Grasp success prediction with quality metrics", Rubert et al.):
#   Tombatossals = Barrett hand on bottle_050 and toaster_001, each printed light and heavy;
#   Apollo       = Schunk SDH on all nine objects, printed once.
# Every key is explained in config/README.md; defaults for keys left out are in
# workflow/schemas/config.schema.yaml.

study: paper_study          # MLflow experiment name
seed: 20190401              # the one seed; every stage derives its own stream from it

objects:                    # stand-ins for the paper's objects (resources/objects/README.md)
  # mass in kg per weight variant; "standard" is the single print used on Apollo.
  bottle_050:
    mesh: resources/objects/bottle_050.obj
    scale: 1.0              # mesh units -> metres
    friction: 0.5           # finger-object friction in the physics
    variants: {light: {mass: 0.15}, heavy: {mass: 0.40}, standard: {mass: 0.25}}
  bottle_047:
    mesh: resources/objects/bottle_047.obj
    variants: {standard: {mass: 0.20}}
  camera_015:
    mesh: resources/objects/camera_015.obj
    variants: {standard: {mass: 0.30}}
  lemon_003:
    mesh: resources/objects/lemon_003.obj
    variants: {standard: {mass: 0.10}}
  bowl_022:
    mesh: resources/objects/bowl_022.obj
    variants: {standard: {mass: 0.15}}
  bowl_025:
    mesh: resources/objects/bowl_025.obj
    variants: {standard: {mass: 0.20}}
  toaster_001:
    mesh: resources/objects/toaster_001.obj
    variants: {light: {mass: 0.25}, heavy: {mass: 0.60}, standard: {mass: 0.40}}
  jar_002:
    mesh: resources/objects/jar_002.obj
    variants: {standard: {mass: 0.25}}
  jar_004:
    mesh: resources/objects/jar_004.obj
    variants: {standard: {mass: 0.30}}

hands:
  barrett:
    sidecar: config/hands/barrett/hand.yaml
    platform: Tombatossals
    candidates: {n_accepted: 400}   # two objects only: more candidates each (>= 5,000 executions)
    objects:                # object -> weight variants tried
      bottle_050: [light, heavy]
      toaster_001: [light, heavy]
  sdh:
    sidecar: config/hands/sdh/hand.yaml
    platform: Apollo
    candidates: {n_accepted: 300, max_attempts: 9000, power_approach_spread_deg: 30}   # low acceptance on the bowls;
                                 # power from within 30 deg of straight down: the fingers are longer than most objects are tall
    objects:
      bottle_050: [standard]
      bottle_047: [standard]
      camera_015: [standard]
      lemon_003: [standard]
      bowl_022: [standard]
      bowl_025: [standard]
      toaster_001: [standard]
      jar_002: [standard]
      jar_004: [standard]

object_prep:
  stable_pose_floor: 0.05   # drop resting poses less likely than this
  max_stable_poses: 4       # keep at most this many, most likely first
  cache_dir: results/.cache/convex
  convex:                   # physics geometry (docs/objects.md, "Convex decomposition")
    # Every bundled object within 2 mm of its mesh (benchmarks/results/convex.md); the vertex cap keeps
    # a hand-object step cheap (docs/simulation.md, "Speed").
    max_hausdorff_mm: 2.0   # mm: bound on the distance between the mesh and its convex parts (warned above)
    threshold: 0.03         # coacd concavity threshold of the first run (lower = more, finer parts)
    max_tries: 2            # coacd runs at most, the threshold halved each time while above the bound
    max_convex_hull: 128    # at most this many parts per object
    preprocess_resolution: 30
    max_part_vertices: 256  # at most this many vertices per coacd part (0: no cap); 64 moved contacts (docs/objects.md, "The vertex cap")

candidates:                 # graspqm.planning.candidates; mm where it says so
  n_accepted: 250           # accepted candidates per hand x object (hands may override)
  max_attempts: 6000        # give up after this many attempts (the shortfall is logged)
  surface_fraction: 0.5     # share of approach lines through surface samples (rest: sphere of directions)
  n_rolls: 12               # roll angles about the approach axis
  standoff_mm: 50           # pre-grasp distance back along the approach
  backoff_min_mm: 2         # precision family: back off in [min, max] after the first touch (the palm stays clear)
  backoff_max_mm: 20
  # families: the share of attempts per grasp family comes from each hand's sidecar (families:), e.g.
  # Barrett power 0.5 / precision 0.3 / antipodal 0.2; override per hand with
  # hands.<hand>.candidates.families (docs/candidates.md, "Grasp families")

metrics:
  mu: 0.5                   # friction coefficient of the linearised cones
  cone_edges: 8             # edges per cone
  soft_finger: false

thresholds:
  method: percentile        # percentile | minmax
  lower: 1                  # percent
  upper: 99                 # percent

simulation:                 # graspqm.simulation; docs/simulation.md explains the protocol
  executions_per_shard: 4000  # target executions per shard (a cluster job of about 2 core-minutes): Barrett pairs 4 shards, SDH pairs 2
  protocol:
    solver_iterations: 100  # converged; pybullet's default 50 lets Barrett grips slip (docs/simulation.md, "The world")
    lift_height: 0.15       # m, small/medium objects (paper)
    lift_height_large: 0.25 # m, large objects (paper)
    large_object_extent: 0.2  # m: an object whose largest extent exceeds this is large
    hold_seconds: 3.0       # s (paper)
    grip_scale: 1.0         # x the real hands' force/torque caps (never tuned to a label mix)
    early_exit: true        # stop a trial once its outcome is settled
    grip_travel_deg: 3.0    # hold: a gripping joint's target 3 deg (3 mm) past where it stopped, at its force cap
    grip_travel_mm: 3.0     #   (docs/simulation.md "The hold": measured against velocity control, .inf)
  exclusion_policy: paper   # paper | outcome: which exceptions keep an execution from voting (both are in label_sensitivity)
  perturbations:
    min_votes: 8            # votes each cluster should reach: redraw rounds after the planned draws while it has fewer
    max_draws: 48           # most draws per (stable pose, weight variant), redraws included (docs/simulation.md, "Enough votes")
    gravity_tilts_deg: [0, 45, 90]   # hold-phase gravity tilts; draw k gets tilt k mod 3 (the nominal draw 0 deg)
    pose_noise:
      samples: 3            # planned draws per (stable pose, weight variant): one per gravity tilt
      translation_m: 0.005  # sigma per palm axis (Dex-Net used about 5 mm)
      rotation_deg: 5.0     # sigma per rotation-vector component
    friction_rel_sigma: 0.0 # relative sigma of finger-object friction (0 = off)
    nominal_first: true     # the first draw is the nominal grasp
