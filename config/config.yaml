# The default preset: quick. `make results` (venv, then `snakemake -j2`) runs it in minutes on
# 2 cores (docs/workflow.md#presets); the report lists what each run cost.
preset:
  name: quick
  quick: true
  description: >
    A scaled-down hopper with the thesis' particles (0.770/0.602 cm, 38/62 %), contact laws and
    material: 25 cm wide instead of 43 cm, and 1500 particles instead of 8750. The width exceeds
    both 2.5 D and D + 30 d at every opening (Nedderman; thesis section 3.2.3), but the box does
    not keep the full hopper's discharge rate: its bed starts low, and it flows slower than the
    full hopper does over its whole discharge (compare the full-size study's 60 deg / 4.5 cm
    run with the grid's), so its rates and empty times compare between its own runs. Two
    angles with four openings each, both material models, one seed per case, and a survival
    study of twelve plastic seeds at 30 deg, 2.9 cm; the thesis' 60 deg / 4.5 cm case at full
    size.
  leaves_out: >
    The angles 0, 30 (outside the survival study) and 45 deg; the openings 3.1, 3.5, 3.7, 4.1,
    4.3 cm; more than one seed per grid case; the full container (43 cm, 8750 particles) and
    the 30 frames per second of the thesis (2 here). Empty times are for 1500 particles and are
    shown scaled by 8750/1500, except the thesis' quoted 60 deg / 4.5 cm case, which the
    full-size study runs at the thesis' own size (both models, one seed, no frames); the other
    quoted case, 0 deg / 2.9 cm (about 90 s of discharge), is run at full size only by
    config/thesis.yaml.
threads_per_run: 1
scene:
  container: {width: 0.25, height: 0.5}
  particles: {count: 1500}
  time: {max_time: 120.0}
  output: {frames_per_second: 2, force_times: [1.0]}
grid:
  angles: [15, 60]
  openings: [0.029, 0.033, 0.039, 0.045]
  models: [plastic, elastic]
  seeds: [0]
survival:
  - {angle: 30, opening: 0.029, model: plastic, seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]}
snapshot: {angle: 60, opening: 0.045, model: plastic, seed: 0}
# The thesis' quoted 60 deg / 4.5 cm case at the thesis' own size (43 cm, 8750 particles), beside
# the experiment's 15.87 s without scaling; its throughput is the report's basis for the full
# study's cost.
full_size:
  scene: {output: {frames_per_second: 0, force_times: []}}
  cases: [{angle: 60, opening: 0.045}]
  models: [plastic, elastic]
  seeds: [0]
# J(D/d), the chance that a discharge jams before it empties: small monodisperse disk hoppers
# (snakemake -j2 jamming, or part of the default target). jam.release: none ends a run at its
# first jam, which is all J needs.
jamming:
  scene:
    container: {width: 0.10, height: 0.25}
    particles: {count: 250, shape: disk, diameters: [0.006], fractions: [1.0]}
    material: {model: elastic}  # disks: line contacts; Thornton & Ning is for spheres
    jam: {release: none}
    time: {max_time: 30.0}
    output: {frames_per_second: 0, force_times: [], forces_at_jams: 0}
  angles: [30, 60]
  openings_over_d: [2.5, 3.0, 3.5, 4.0, 4.5]
  seeds: 12
# How much the empty time and the jam count depend on how jams are released (snakemake -j2
# release_study, or part of the default target): the preset's own scene (its 15 deg runs are
# shared with the grid), at the two smallest openings, flat and 15 deg; the default tap
# (horizontal, 0.05 m/s growing to 0.5 M g d) against a weaker tap and the thesis' random kicks.
release_study:
  scene:
    container: {width: 0.25, height: 0.5}
    particles: {count: 1500}
    time: {max_time: 120.0}
    output: {frames_per_second: 2, force_times: [1.0]}
  angles: [0, 15]
  openings: [0.029, 0.033]
  model: plastic
  seeds: 2
  releases:
    - {release: tap}
    - {release: tap, tap_speed: 0.025, max_energy: 0.125}
    - {release: kick, max_energy: 0.5}
