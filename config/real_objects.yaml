# Real object models that are not our stand-ins: the meshes pybullet ships in pybullet_data (a scanned
# Stanford bunny, a modelled duck and mug, a soccer ball), at the scales that make them table-top objects
# (their files are in arbitrary units). All three hands on all four, one weight each.
#   make real-objects   (snakemake --cores 2 --configfile config/real_objects.yaml --directory runs/real_objects)
# Label shares per hand: runs/real_objects/results/tables/families.md and the README ("Real objects").
# Every key not given here takes the default of workflow/schemas/config.schema.yaml.

study: real_objects
seed: 20190401

objects:
  bunny:                      # Stanford bunny, a real scan; file units ~2 -> 12 cm tall
    mesh: pybullet_data://bunny.obj
    scale: 0.06
    variants: {standard: {mass: 0.20}}
  duck:                       # the COLLADA duck; ~1.6 units -> 10 cm long (not watertight: hull mass properties)
    mesh: pybullet_data://duck.obj
    scale: 0.06
    variants: {standard: {mass: 0.15}}
  mug:                        # a mug in metres, 8 cm across, with a handle (not watertight)
    mesh: pybullet_data://objects/mug.obj
    scale: 1.0
    variants: {standard: {mass: 0.25}}
  soccerball:                 # a ball of 1 unit -> 8 cm across
    mesh: pybullet_data://soccerball.obj
    scale: 0.08
    variants: {standard: {mass: 0.10}}

hands:
  barrett:
    sidecar: config/hands/barrett/hand.yaml
    platform: Tombatossals
    candidates: {n_accepted: 120}
    objects: {bunny: [standard], duck: [standard], mug: [standard], soccerball: [standard]}
  sdh:
    sidecar: config/hands/sdh/hand.yaml
    platform: Apollo
    candidates: {n_accepted: 120, max_attempts: 6000}
    objects: {bunny: [standard], duck: [standard], mug: [standard], soccerball: [standard]}
  parallel_jaw:
    sidecar: config/hands/parallel_jaw/hand.yaml
    platform: parallel jaw
    candidates: {n_accepted: 120}
    objects: {bunny: [standard], duck: [standard], mug: [standard], soccerball: [standard]}
