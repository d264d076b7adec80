# The full study of the thesis (docs/model.md#scene): 8750 particles in the 43 cm hopper.
#   snakemake -j2 --configfile config/thesis.yaml      (report states its expected core-hours)
preset:
  name: thesis
  quick: false
  description: >
    The thesis' study at full size: angles 0-60 deg by 15, openings 2.9-4.5 cm by 0.2, elastic
    and plastic, one seed per case; and its survival study: 20 plastic seeds at 30 deg and at
    15 deg, D = 3.5 cm.
  leaves_out: >
    Nothing of the thesis' grid. Frames are written at 5 per second instead of 30 to keep files
    small; set scene.output.frames_per_second to 30 for the thesis' movies.
threads_per_run: 2
scene:
  container: {width: 0.43, height: 1.2}
  particles: {count: 8750}
  output: {frames_per_second: 5, forces_at_jams: 10, force_times: [2.0, 5.0]}  # small outlets jam 50+ times
  time: {max_time: 400.0}
grid:
  angles: [0, 15, 30, 45, 60]
  openings: [0.029, 0.031, 0.033, 0.035, 0.037, 0.039, 0.041, 0.043, 0.045]
  models: [plastic, elastic]
  seeds: [0]
survival:
  - {angle: 30, opening: 0.035, model: plastic, seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19]}
  - {angle: 15, opening: 0.035, model: plastic, seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19]}
snapshot: {angle: 60, opening: 0.045, model: plastic, seed: 0}
# J(D/d) of small monodisperse disk hoppers, 40 discharges per point, each ending at its first
# jam (jam.release: none); about a core-hour in all.
jamming:
  scene:
    container: {width: 0.10, height: 0.25}
    particles: {count: 250, shape: disk, diameters: [0.006], fractions: [1.0]}
    material: {model: elastic}  # disks: line contacts; Thornton & Ning is for spheres
    jam: {release: none}
    time: {max_time: 30.0}
    output: {frames_per_second: 0, force_times: [], forces_at_jams: 0}
  angles: [0, 30, 60]
  openings_over_d: [2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0]
  seeds: 40
# How much the empty time and the jam count depend on how jams are released: full size, the
# preset's own scene (the seed-0 runs with the default tap are the grid's), the default tap
# against a weaker tap and the thesis' random kicks, 2 seeds.
release_study:
  scene:
    container: {width: 0.43, height: 1.2}
    particles: {count: 8750}
    output: {frames_per_second: 5, forces_at_jams: 10, force_times: [2.0, 5.0]}
    time: {max_time: 400.0}
  angles: [0, 15]
  openings: [0.029, 0.033]
  model: plastic
  seeds: 2
  releases:
    - {release: tap}
    - {release: tap, tap_speed: 0.025, max_energy: 0.125}
    - {release: kick}
# Which sub-model moves the angle dependence (snakemake -j2 model_study --configfile
# config/thesis.yaml --set-threads simulate=1; not in the default target; docs/findings.md#angle):
# the 25 cm box of 1500 disks between plates that carry the wedge's load (the sequential
# calibration's model at mu_p kappa = 0.01), the reference and five variants, at 15 and 60 deg,
# D = 4.5 cm, 2 seeds: 24 runs of the box (spheres with the thesis' model among them).
model_study:
  scene:
    container: {width: 0.25, height: 0.5}
    particles: {count: 1500, shape: disk}
    material: {model: elastic}
    friction: {particle: 0.75}
    plates: {load: 0.0, friction: 0.5, wedge: 0.02}
    time: {max_time: 60.0}
    output: {frames_per_second: 0, force_times: [], forces_at_jams: 0}
  angles: [15, 60]
  openings: [0.045]
  seeds: 2
  variants:
    - {name: "disks, wedge plates (reference)"}
    - {name: "rolling resistance 0.1", scene: {rolling: {model: epsd2, friction: 0.1}}}
    - {name: "restitution 0.5", scene: {material: {restitution: {target: 0.5}}}}
    - {name: "size spread 10 %", scene: {particles: {spread: 0.1}}}
    - {name: "wall friction 0.8", scene: {friction: {wall: 0.8}}}
    - {name: "spheres, no plates, plastic (thesis)",
       scene: {particles: {shape: sphere}, material: {model: plastic}, friction: {particle: 0.5},
               plates: {friction: 0.0, wedge: 0.0}}}
# Calibration to the experiment (snakemake -j2 calibrate --configfile config/thesis.yaml
# --set-threads simulate=1; not part of the default target; docs/analyses.md#calibration). The model: the
# experiment's disks between its plates: disks (Hertz line contacts; elastic, since Thornton &
# Ning is for spheres) with face friction on the plates at a load of 0.2 of each disk's weight;
# free: the particle friction mu (0.2-0.9) and the plate friction (0-1, i.e. mu_p N up to 0.2 m g).
# Steady flux in the quick preset's 25 cm container (which does not keep the full hopper's rate:
# hence flux_ratio below), at the experiment's two Beverloo lines, 15 and 60 deg, D = 2.9, 3.7, 4.5 cm; 16 Latin
# hypercube points x 2 seeds, and the thesis' model (spheres, plastic, mu 0.5) as the reference:
# (12 + 1) x 6 x 2 = 156 runs of 1500 particles, about 3.5 core-hours (1.8 h on 2 cores with
# --set-threads simulate=1), from the measured cost below. The scheduling estimate
# (hopper_sim.campaign.calibration_cost, the generous one SLURM jobs ask for) is higher. The fit
# itself takes seconds. The final check is the calibrated preset (results/thesis/calibrated.yaml
# -> config/calibrated.yaml): its full-size grid runs the quoted 60 deg / 4.5 cm and
# 0 deg / 2.9 cm cases. Adding checks: [{angle: 0, opening: 0.029}] predicts the 0 deg / 2.9 cm
# empty time in the hold-out table too, for 26 more runs (more than 2 hours on 2 cores).
calibration:
  scene:
    container: {width: 0.25, height: 0.5}
    particles: {count: 1500}
    time: {max_time: 60.0}
    output: {frames_per_second: 0, force_times: [], forces_at_jams: 0}
  model:
    particles: {shape: disk}
    material: {model: elastic}
    plates: {load: 0.2}
  parameters:
    friction.particle: [0.2, 0.9]
    plates.friction: [0.0, 1.0]
  # Measured: the 56 runs of a 6-point design at 2.9 and 4.5 cm took 1.27 core-hours
  # (81 s a run on average, the 2.9 cm runs the slowest), 39 min on 2 cores. 12 points at the three
  # openings are 156 runs, about 3.5 core-hours: 1.8 h on 2 cores.
  design: {points: 12, method: lhs, seed: 0}
  seeds: 2
  angles: [15, 60]
  openings: [0.029, 0.037, 0.045]
  reference: true
  # The 25 cm box does not keep the rate: the full hopper's flow slows as its bed drains into the
  # funnel (60 deg / 4.5 cm: 82 g/s over the first fifth, 66 g/s over the last tenth), and over
  # its whole discharge it is faster than the small box's steady rate. Measured with
  # hopper-sim flux-ratio (docs/analyses.md#calibration) on full-size runs (seed 0) and 25 cm runs (seeds
  # 0, 1) of the first calibrated model (disks, elastic, mu = 0.7412, plates 0.2 / 0.099),
  # jam stops left out; 15 deg / 2.9 cm (about an hour and a half at full size here) is held at
  # the 4.5 cm value. They hold near that point only: at the refitted one (mu = 0.9, plates 1)
  # 15 deg / 4.5 cm measures 0.893.
  flux_ratio:
    - {angle: 15, opening: 0.045, ratio: 1.081}
    - {angle: 60, opening: 0.029, ratio: 1.077}
    - {angle: 60, opening: 0.045, ratio: 1.136}
  # The thesis' model (plastic spheres), measured at 60 deg / 4.5 cm only: 11.99 s at full size
  # (85.5 g/s) against the 25 cm box's steady 78.4 g/s (as the experiment's disks).
  reference_flux_ratio: 1.09
  holdout: {fit: [15], predict: [60]}
  bootstrap: 200
