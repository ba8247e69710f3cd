$schema: "https://json-schema.org/draft/2020-12/schema"
title: graspqm workflow config
description: >
  Validated at the start of every run; defaults below are filled in for keys a config leaves out.
  config/README.md explains each key and the study the default config encodes.
type: object
required: [objects, hands]
additionalProperties: false

definitions:
  name:
    type: string
    pattern: "^[a-z0-9_]+$"

properties:
  study:
    type: string
    default: paper_study
    description: Study name; the MLflow experiment every model run of this config lands in.
  seed:
    type: integer
    minimum: 0
    default: 20190401
    description: The one seed; every stage derives its own stream from it and the ids it works on.

  objects:
    type: object
    description: Object meshes by name (snake_case).
    minProperties: 1
    propertyNames: {$ref: "#/definitions/name"}
    additionalProperties:
      type: object
      required: [mesh, variants]
      additionalProperties: false
      properties:
        mesh:
          type: string
          description: OBJ/STL/PLY path; relative paths are taken from the working directory, else from the repository.
        scale:
          type: number
          exclusiveMinimum: 0
          default: 1.0
          description: Mesh units to metres (0.001 for a mesh in millimetres).
        allow_any_size:
          type: boolean
          description: >
            Accept a largest extent (after scale) outside 1 mm - 5 m; without it such an object stops
            the run (outside 5 mm - 1 m it is only a warning).
        friction:
          type: number
          minimum: 0
          default: 0.5
          description: Finger-object friction coefficient used by the simulation (the metrics use metrics.mu).
        variants:
          type: object
          description: Weight variants by name, each with a mass (kg) or a density (kg/m^3).
          minProperties: 1
          propertyNames: {$ref: "#/definitions/name"}
          additionalProperties:
            type: object
            additionalProperties: false
            properties:
              mass: {type: number, exclusiveMinimum: 0}
              density: {type: number, exclusiveMinimum: 0}
            oneOf:
              - required: [mass]
              - required: [density]

  hands:
    type: object
    description: Hands by name, each with its sidecar and the objects (and weight variants) it is tried on.
    minProperties: 1
    propertyNames: {$ref: "#/definitions/name"}
    additionalProperties:
      type: object
      required: [sidecar, objects]
      additionalProperties: false
      properties:
        sidecar:
          type: string
          description: Path of the hand's sidecar YAML (its URDF path is given inside, relative to it).
        candidates:
          type: object
          default: {}
          description: Overrides of the candidates section for this hand (e.g. more candidates for a hand with fewer objects).
        platform:
          type: string
          default: ""
          description: Name of the robot platform in the paper (Tombatossals, Apollo); shown in tables.
        objects:
          type: object
          minProperties: 1
          description: Object name -> list of that object's weight variants this hand is tried with.
          propertyNames: {$ref: "#/definitions/name"}
          additionalProperties:
            type: array
            minItems: 1
            items: {$ref: "#/definitions/name"}

  object_prep:
    type: object
    default: {}
    additionalProperties: false
    properties:
      stable_pose_floor:
        type: number
        minimum: 0
        maximum: 1
        default: 0.05
        description: Stable resting poses with a probability below this are dropped.
      max_stable_poses:
        type: integer
        minimum: 1
        default: 6
        description: At most this many stable poses per object, most likely first.
      stable_pose_merge_deg:
        type: number
        minimum: 0
        default: 15
        description: Resting facets whose normals are this close (degrees) are one pose; 0 disables.
      keep_upright_pose:
        type: boolean
        default: true
        description: Keep the modelled (base-down) pose whenever it is stable, even below the floor.
      cache_dir:
        type: string
        default: results/.cache/convex
        description: Where convex decompositions are cached, keyed by mesh and parameters.
      convex:
        type: object
        default: {}
        description: The convex decomposition used by the physics (coacd, graspqm.convex.convex_decomposition).
        properties:
          max_hausdorff_mm: {type: number, exclusiveMinimum: 0, default: 2.0, description: "Bound on the Hausdorff distance between the mesh and its convex parts, mm; coacd reruns finer while above it, and an object still above it is warned about."}
          threshold: {type: number, exclusiveMinimum: 0, default: 0.03, description: "coacd concavity threshold of the first run (lower = more parts)."}
          max_tries: {type: integer, minimum: 1, default: 2, description: "coacd runs at most per object; each rerun halves the threshold (refine_factor)."}
          refine_factor: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.5, description: "Threshold factor from one coacd run to the next."}
          max_convex_hull: {type: integer, default: 128, description: "Upper bound on the number of parts (-1 = no bound)."}
          max_part_vertices: {type: integer, minimum: 0, default: 256, description: "Each of coacd's parts simplified to at most this many vertices (0 = as coacd made it; a convex object's own hull is kept whole)."}
          preprocess_resolution: {type: integer, minimum: 10, default: 30, description: "coacd manifold pre-processing resolution."}

  candidates:
    type: object
    default: {}
    description: Candidate sampling and kinematic closing (graspqm.planning.sampler_params.SamplerParams).
    additionalProperties: false
    properties:
      n_accepted: {type: integer, minimum: 1, default: 100, description: "Accepted candidates wanted per hand x object."}
      max_attempts: {type: integer, minimum: 1, description: "Attempts before giving up (default 20 x n_accepted); the shortfall is logged and in the summary."}
      surface_fraction: {type: number, minimum: 0, maximum: 1, default: 0.5, description: "Share of approach lines through surface samples (rest from a sphere of directions)."}
      sphere_offset: {type: number, minimum: 0, default: 0.3, description: "Sphere lines pass the centre of mass up to this fraction of rho sideways."}
      n_rolls: {type: integer, minimum: 0, default: 12, description: "Roll angles about the approach axis (0 = continuous)."}
      standoff_mm: {type: number, minimum: 0, default: 50, description: "Pre-grasp distance back along the approach, mm."}
      backoff_min_mm: {type: number, minimum: 0, default: 2, description: "Precision family: back off at least this after the first touch, mm (the palm stays clear)."}
      backoff_max_mm: {type: number, minimum: 0, default: 20, description: "Precision family: back off at most this after the first touch, mm."}
      families:
        type: object
        description: "Share of attempts per grasp family (docs/candidates.md, Grasp families); default: the hand sidecar's families."
        additionalProperties: false
        minProperties: 1
        properties:
          power: {type: number, minimum: 0}
          precision: {type: number, minimum: 0}
          antipodal: {type: number, minimum: 0}
      power_offset: {type: number, minimum: 0, default: 0.1, description: "Power lines pass the centre of mass up to this fraction of rho sideways."}
      power_approach_spread_deg: {type: number, minimum: 0, maximum: 90, default: 90, description: "Power approaches within this of straight down, deg (90: the whole half-space the table leaves free)."}
      power_min_fingers: {type: integer, minimum: 0, default: 2, description: "A power candidate needs this many fingers touching besides the palm side (the fingers wrap)."}
      power_opposition_deg: {type: number, minimum: 0, maximum: 180, default: 120, description: "A power candidate needs two fingers whose contact normals, seen along the approach, are at least this far apart, deg (the fingers squeeze from opposite sides; 0: any)."}
      power_roll_sigma_deg: {type: number, minimum: 0, default: 10, description: "Spread of the power roll about the one that puts the hand's opposition across the object's narrowest width, deg."}
      pair_margin_mm: {type: number, minimum: 0, default: 10, description: "Antipodal: the hand pre-closes to between this and this + 20 mm wider than the pair, mm."}
      pair_depth_tol_mm: {type: number, minimum: 0, default: 10, description: "Antipodal: a touch this much before the fingertip pads reach the pair still counts, mm."}
      pair_approach_spread_deg: {type: number, minimum: 0, maximum: 90, default: 60, description: "Antipodal approaches turn about the pair's axis up to this either side of the most downward one, deg."}
      table_stops_fingers: {type: boolean, default: true, description: "While closing, a finger stops at the table of the pose the attempt was drawn for (or the first whose table the open hand clears), as at the object; a candidate a table stopped is feasible in that pose only."}
      free_redraws: {type: integer, minimum: 0, default: 8, description: "Redraw a line on which the open hand meets the table in every pose (or misses the object) up to this many times; counted as lines_redrawn."}
      retire_after: {type: integer, minimum: 0, default: 500, description: "A family that accepted nothing in this many of its attempts on an object is no longer drawn there (warned; summary row retired); 0: never."}
      touch_tol_mm: {type: number, exclusiveMinimum: 0, default: 0.5, description: "A link this close stops moving, mm."}
      contact_tol_mm: {type: number, exclusiveMinimum: 0, default: 1.0, description: "A link this close at the end is a contact, mm."}
      max_penetration_mm: {type: number, minimum: 0, default: 1.0, description: "Reject deeper penetration, mm."}
      table_clearance_mm: {type: number, minimum: 0, default: 1.0, description: "Feasible when every hand vertex stays this far above the table, mm."}
      require_feasible: {type: boolean, default: true, description: "Reject candidates infeasible in every stable pose (the paper selected feasible ones)."}
      merge_radius_mm: {type: number, minimum: 0, default: 3.0, description: "Merge contacts of one link closer than this, mm."}

  metrics:
    type: object
    default: {}
    additionalProperties: false
    properties:
      mu: {type: number, minimum: 0, default: 0.5, description: "Friction coefficient of the linearised cones."}
      cone_edges: {type: integer, minimum: 3, default: 8, description: "Edges per linearised friction cone."}
      soft_finger: {type: boolean, default: false, description: "Add a torsional column per contact to G (changes Q_A1 for two contacts)."}

  thresholds:
    type: object
    default: {}
    additionalProperties: false
    properties:
      method: {type: string, enum: [percentile, minmax], default: percentile, description: "How the per-hand lower/upper thresholds are set."}
      lower: {type: number, minimum: 0, maximum: 100, default: 1, description: "Lower percentile (method percentile)."}
      upper: {type: number, minimum: 0, maximum: 100, default: 99, description: "Upper percentile (method percentile)."}

  simulation:
    type: object
    default: {}
    description: Physics executions (graspqm.simulation); docs/simulation.md explains every protocol key.
    additionalProperties: false
    properties:
      executions_per_shard:
        type: integer
        minimum: 1
        default: 4000
        description: >
          Target executions per simulation shard (a cluster job). A hand x object gets
          ceil(n_accepted x max_stable_poses x weight variants x pose-noise samples / this) shards, an
          upper bound on its executions known before any job runs; candidate k goes to shard k mod that.
          4,000 is about 2 minutes of one core (docs/scaling.md), so a 1M-execution study makes about 250 shards.
      exclusion_policy:
        type: string
        enum: [paper, outcome]
        default: paper
        description: >
          Which protocol exceptions keep an execution from voting (docs/simulation.md, "Exclusion policies").
          paper: the paper's (approach/table collision, object unstable before the grasp, dropped while
          closing); outcome: noisy trials that touched on the way are scored by their final state and
          dropped_while_closing is unstable; only nominal collisions, infeasible poses, an object moving
          before the grasp and unstable_simulation stay excluded. The headline datasets and tables use it;
          results/tables/label_sensitivity shows both.
      shards:
        type: [integer, "null"]
        minimum: 1
        default: null
        description: Fixed shards per hand x object, overriding executions_per_shard (null = size by executions_per_shard).
      protocol:
        type: object
        default: {}
        description: >
          graspqm.simulation.Protocol keys (it rejects unknown ones when the workflow loads): time_step_hz, solver_iterations,
          approach_speed (m/s), close_timeout (s), grip_scale, lift_height (m), lift_height_large (m),
          large_object_extent (m), hold_seconds (s), early_exit, ...
        properties:
          solver_iterations: {type: integer, minimum: 1, default: 100, description: "pybullet solver iterations per step; 100 is converged (200 changes no outcome beyond chaos), pybullet's default 50 lets Barrett grips slip (docs/simulation.md, \"The world\")."}
          lift_height: {type: number, exclusiveMinimum: 0, default: 0.15, description: "Lift for small/medium objects, m (paper 15 cm)."}
          lift_height_large: {type: number, exclusiveMinimum: 0, default: 0.25, description: "Lift for large objects, m (paper 25 cm)."}
          large_object_extent: {type: number, exclusiveMinimum: 0, default: 0.2, description: "Largest extent above which an object is large, m."}
          hold_seconds: {type: number, minimum: 0, default: 3.0, description: "Hold after the lift, s (paper 3 s)."}
          grip_scale: {type: number, exclusiveMinimum: 0, default: 1.0, description: "Multiplies the real hands' force/torque caps; never tuned to a label mix."}
          early_exit: {type: boolean, default: true, description: "Stop a trial once its outcome is settled."}
          rigid_object: {type: boolean, default: true, description: "The object and the table as Bullet rigid bodies (maximal coordinates), not one-link multibodies: the same bodies on a cheaper solver path, outcomes within chaos of the multibody's (docs/simulation.md, \"The world\")."}
          run_on_collisions: {type: boolean, default: true, description: "A noisy trial runs on through an approach/table collision and records its final state (final_outcome) for the outcome exclusion policy; false: it stops there (the outcome policy then excludes it too)."}
          tilt_speed_deg: {type: number, exclusiveMinimum: 0, default: 90.0, description: "Mean speed of the palm's turn of a gravity tilt, deg/s (minimum-jerk path)."}
          tilt_settle_seconds: {type: number, minimum: 0, default: 0.0, description: "After the turn, this long before the hold's clock starts, s (0: the hold's settled test already waits for 0.5 s at rest)."}
          approach_clearance_mm: {type: number, minimum: 0, default: 3.0, description: "The approach's physics starts where the hand first comes this close to the object or the table (the path before it is clear: skipped, same outcomes), mm; 0 simulates the whole path."}
          close_control_every: {type: integer, minimum: 1, default: 1, description: "Physics steps per closing-controller tick (touches are seen every tick)."}
          close_slow_zone_mm: {type: number, minimum: 0, default: 10.0, description: "A finger this close to the object slows down while closing, mm."}
          close_creep: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.1, description: "Slowest closing speed near the object, fraction of the joint's speed."}
          grip_travel_deg: {type: number, minimum: 0, default: 3.0, description: "Hold: a gripping revolute joint's target this far past where it stopped, pressing with its cap (.inf: velocity control, unbounded travel), deg."}
          grip_travel_mm: {type: number, minimum: 0, default: 3.0, description: "The same for prismatic joints, mm."}
          hold_settled_seconds: {type: number, minimum: 0, default: 0.5, description: "Early exit in the hold: the grasp at rest in the palm frame this long, s."}
          hold_settled_mm: {type: number, minimum: 0, default: 0.5, description: "Rest tolerance of the object's position in the palm frame (and of prismatic joints), mm."}
          hold_settled_deg: {type: number, minimum: 0, default: 0.5, description: "Rest tolerance of the object's orientation in the palm frame and of revolute joints, deg."}
      perturbations:
        type: object
        default: {}
        additionalProperties: false
        properties:
          pose_noise:
            type: object
            default: {}
            additionalProperties: false
            properties:
              samples: {type: integer, minimum: 1, default: 2, description: "Pose-noise draws K per (stable pose, weight variant)."}
              translation_m: {type: number, minimum: 0, default: 0.005, description: "Sigma per palm axis, m (Dex-Net about 5 mm)."}
              rotation_deg: {type: number, minimum: 0, default: 5.0, description: "Sigma per rotation-vector component, degrees."}
          friction_rel_sigma: {type: number, minimum: 0, default: 0.0, description: "Relative sigma of the finger-object friction (0 = off)."}
          min_votes:
            type: integer
            minimum: 1
            default: 8
            description: >
              Voting executions each cluster (candidate) should get: after pose_noise.samples draws per
              (stable pose, weight variant) more draws are run, one round over every feasible pose and
              variant at a time, while the cluster has fewer votes under exclusion_policy (up to max_draws).
              Clusters still short are counted (short_clusters) and left out of the datasets.
          max_draws:
            type: integer
            minimum: 0
            default: 48
            description: Most draws per (stable pose, weight variant), redraws included (0 = pose_noise.samples; else >= it).
          settle_fragile:
            type: boolean
            default: false
            description: >
              Stop drawing a cluster's votes once it has a stable and an unstable one (it is Fragile whatever
              follows), even below min_votes; such clusters stay in the datasets with fewer votes (a wider
              success-rate interval). Saves physics; off by default so every dataset cluster has min_votes.
          gravity_tilts_deg:
            type: array
            minItems: 1
            items: {type: number, minimum: 0, maximum: 180}
            default: [0, 45, 90]
            description: >
              Hold-phase gravity tilts, deg: after the lift the palm turns by the tilt about a horizontal axis
              through the object's centre of mass and holds. Draw k gets tilt k mod n (the nominal draw 0 the
              first), the same for every weight variant.
          nominal_first: {type: boolean, default: true, description: "The first draw of each (pose, variant) is the nominal grasp."}

  datasets:
    type: object
    default: {}
    description: >
      Pooled datasets: name -> hands. Every hand also gets a dataset of its own name; when this is
      empty and there are several hands, one "combined" dataset pools them all.
    propertyNames: {$ref: "#/definitions/name"}
    additionalProperties:
      type: array
      minItems: 1
      items: {$ref: "#/definitions/name"}

  models:
    type: object
    default: {}
    description: Model selection (graspqm.learning.experiments.study_specs); docs/models.md explains the experiments.
    additionalProperties: false
    properties:
      table1_dataset: {type: ["string", "null"], default: null, description: "Dataset of Table I (default: barrett, the paper's Tombatossals)."}
      table2_dataset: {type: ["string", "null"], default: null, description: "Dataset of Table II (default: combined)."}
      beyond_datasets: {type: ["array", "null"], items: {type: string}, default: null, description: "Datasets of the beyond-the-paper experiments (default: all)."}
      cv_folds: {type: integer, minimum: 2, default: 5, description: "Cross-validation folds inside the training part (grouped by grasp_id)."}
      test_size: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.2, description: "Held-out test fraction (grouped by grasp_id)."}
      paper_splits:
        type: array
        items: {enum: [grouped, random]}
        default: [grouped, random]
        description: Splits of the paper's experiments; random is the paper's leaky setting, run to show the leak.
      beyond_classifiers:
        type: array
        items: {enum: [knn, tree, random_forest, gradient_boosting, svm, logistic, mlp]}
        default: [knn, tree, random_forest, gradient_boosting, svm, logistic, mlp]
      beyond_feature_sets:
        type: array
        items: {enum: [seven, extended]}
        default: [seven, extended]
        description: seven = the paper's metrics; extended = + epsilon, force closure, contact count.
      logo_classifiers:
        type: array
        items: {enum: [knn, tree, random_forest, gradient_boosting, svm, logistic, mlp]}
        default: [tree, logistic]
        description: Classifiers evaluated leave-one-object-out.
      grids:
        type: object
        default: {}
        description: Classifier -> {parameter -> list of values} (the classifier's own parameter names); missing ones use graspqm.learning.experiments.DEFAULT_GRIDS.
      max_train_rows:
        type: ["object", "null"]
        default: null
        description: Classifier -> training-row cap (seeded stratified subsample); null = graspqm.learning.experiments.DEFAULT_MAX_TRAIN_ROWS.

  report:
    type: object
    default: {}
    additionalProperties: false
    properties:
      n_per_category: {type: integer, minimum: 1, default: 2, description: "Example grasps rendered per category, hand and object."}
      size: {type: integer, minimum: 64, default: 320, description: "Render size in pixels."}
