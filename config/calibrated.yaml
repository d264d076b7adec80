# Generated on 2026-12-15 by: snakemake -j2 calibrate --configfile config/thesis.yaml EXTRA.yaml
# --set-threads simulate=1, with EXTRA.yaml = {calibration: {design: {points: 6, method: lhs, seed: 0},
# openings: [0.029, 0.045]}}: a reduced design of 56 runs (1.27 core-hours, 39 min on 2 cores),
# refitted with the box corrections of config/thesis.yaml (calibration.flux_ratio) by the same command
# with --rerun-triggers mtime --forcerun calibration_fit: the fit only, on those runs, made before the
# disks' line-contact solve changed, a change of round-off size only. The estimate sits
# at the corner of the parameter box and misses both lines at once (chi2/dof = 19.9). At full size
# (seed 0) it empties 60 deg / 4.5 cm in 15.39 s (experiment 15.87 s), but flows 20 % below the
# experiment at 15 deg / 4.5 cm and jams half the time at 0 deg / 2.9 cm: the box correction
# depends on the parameters (README "Calibration").
# Written by snakemake calibrate (hopper_sim.analysis.calibration.calibrated_preset):
# the 'thesis' preset with the calibrated model.
# snakemake -j2 --configfile THIS_FILE runs it.
preset:
  name: calibrated
  quick: false
  description: 'The ''thesis'' preset with the model calibrated to the experiment''s Beverloo lines by
    snakemake calibrate (particles.shape: disk, material.model: elastic, plates.load: 0.2; friction.particle
    = 0.9 [0.398, 0.9]; plates.friction = 1 [0, 1], 95 % bootstrap intervals).'
  leaves_out: "Nothing of the thesis' grid. Frames are written at 5 per second instead of 30 to keep files\
    \ small; set scene.output.frames_per_second to 30 for the thesis' movies.\n The grid runs the calibrated\
    \ model only."
threads_per_run: 2
scene:
  container:
    width: 0.43
    height: 1.2
  particles:
    count: 8750
    shape: disk
  output:
    frames_per_second: 5
    forces_at_jams: 10
    force_times:
    - 2.0
    - 5.0
  time:
    max_time: 400.0
  material:
    model: elastic
  plates:
    load: 0.2
    friction: 1.0
  friction:
    particle: 0.9
grid:
  angles:
  - 0
  - 15
  - 30
  - 45
  - 60
  openings:
  - 0.029
  - 0.031
  - 0.033
  - 0.035
  - 0.037
  - 0.039
  - 0.041
  - 0.043
  - 0.045
  models:
  - elastic
  seeds:
  - 0
survival:
- angle: 30
  opening: 0.035
  model: elastic
  seeds:
  - 0
  - 1
  - 2
  - 3
  - 4
  - 5
  - 6
  - 7
  - 8
  - 9
  - 10
  - 11
  - 12
  - 13
  - 14
  - 15
  - 16
  - 17
  - 18
  - 19
- angle: 15
  opening: 0.035
  model: elastic
  seeds:
  - 0
  - 1
  - 2
  - 3
  - 4
  - 5
  - 6
  - 7
  - 8
  - 9
  - 10
  - 11
  - 12
  - 13
  - 14
  - 15
  - 16
  - 17
  - 18
  - 19
snapshot:
  angle: 60
  opening: 0.045
  model: elastic
  seed: 0
jamming:
  scene:
    container:
      width: 0.1
      height: 0.25
    particles:
      count: 250
      shape: disk
      diameters:
      - 0.006
      fractions:
      - 1.0
    material:
      model: elastic
    jam:
      release: none
    time:
      max_time: 30.0
    output:
      frames_per_second: 0
      force_times: []
      forces_at_jams: 0
  angles:
  - 0
  - 30
  - 60
  openings_over_d:
  - 2.0
  - 2.5
  - 3.0
  - 3.5
  - 4.0
  - 4.5
  - 5.0
  seeds: 40
release_study:
  scene:
    container:
      width: 0.43
      height: 1.2
    particles:
      count: 8750
      shape: disk
    output:
      frames_per_second: 5
      forces_at_jams: 10
      force_times:
      - 2.0
      - 5.0
    time:
      max_time: 400.0
    material:
      model: elastic
    plates:
      load: 0.2
      friction: 1.0
    friction:
      particle: 0.9
  angles:
  - 0
  - 15
  openings:
  - 0.029
  - 0.033
  model: elastic
  seeds: 2
  releases:
  - release: tap
  - release: tap
    tap_speed: 0.025
    max_energy: 0.125
  - release: kick
verify:
  integrators:
  - verlet
  - verlet_predicted
  - euler
  safeties:
  - 0.025
  - 0.05
  - 0.1
  - 0.2
  - 0.4
  reference_safety: 0.0125
  speeds:
  - 0.1
  - 0.5
  - 2.0
  seeds:
  - 0
  - 1
  - 2
  - 3
  - 4
  - 5
  - 6
  - 7
  - 8
  - 9
  scene: {}
  stability_cases: null
